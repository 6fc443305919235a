//! The corners localiser's start search: positions over the start area,
//! and the fix the search takes from them.

use super::{CornersLocaliser, Fix, THROUGH_WALLS_MAX};
use pico_world::{Pose2, Vec2};

/// The start search also tries positions this far apart over the start
/// area, so that every place in it is within the wide gate of one, m.
const START_SPACING_M: f64 = 0.4;

/// Positions `START_SPACING_M` apart over the polygon `area` (its cells'
/// centres that lie inside it); none for an area too small to need them.
pub(super) fn grid(area: &[Vec2]) -> Vec<Vec2> {
    if area.len() < 3 {
        return Vec::new();
    }
    let (lo, hi) = pico_world::grid::bounds(area);
    let (nx, ny) = (
        ((hi.x - lo.x) / START_SPACING_M).ceil().max(1.0) as usize,
        ((hi.y - lo.y) / START_SPACING_M).ceil().max(1.0) as usize,
    );
    if nx * ny <= 1 {
        return Vec::new();
    }
    let (dx, dy) = ((hi.x - lo.x) / nx as f64, (hi.y - lo.y) / ny as f64);
    (0..nx)
        .flat_map(|i| (0..ny).map(move |j| (i, j)))
        .map(|(i, j)| Vec2::new(lo.x + (i as f64 + 0.5) * dx, lo.y + (j as f64 + 0.5) * dy))
        .filter(|&p| pico_world::geometry::point_in_polygon(p, area))
        .collect()
}

impl CornersLocaliser {
    /// The start search's fix: from the candidate and from every position
    /// over the start area, the one with the most consistent corners (the
    /// candidate's on a tie) from which the laser sees through no map wall.
    pub(super) fn start_fix(&self, corners: &[Vec2], beams: &[Vec2]) -> Option<Fix> {
        let mut best: Option<Fix> = None;
        for p in std::iter::once(self.pose.p).chain(self.starts.iter().copied()) {
            let around = Pose2 {
                p,
                yaw: self.pose.yaw,
            };
            let Some(f) = self.locate(corners, around, self.sweep(), self.gate()) else {
                continue;
            };
            if best.is_some_and(|b| b.inliers >= f.inliers)
                || self.through_walls(beams, f.pose) > THROUGH_WALLS_MAX
            {
                continue;
            }
            best = Some(f);
        }
        best
    }
}
