//! The known map's walls where the laser does not look. The laser covers
//! ±2 rad and the footprint's rear corners lie at ±2.28 rad: what PICO
//! backs, slides or turns its rear into may never have been in view (the
//! wall of a room beyond a doorway's jamb, as PICO goes in sideways). In
//! the hospital the walls and cabinets are known: drive judges them there
//! as it judges what it sees, from the localiser's pose. Where the laser
//! looks it shows the truth, and nothing is added.

use crate::field;
use crate::memory::REACH_M;
use pico_ipc_types::Beam;
use pico_world::{Map, Pose2, Segment, Vec2};

/// The points are this far apart along a wall, m.
const SPACING_M: f64 = 0.015;

/// The map's walls and cabinet sides.
#[derive(Debug, Clone, Default)]
pub struct KnownWalls {
    walls: Vec<Segment>,
}

impl KnownWalls {
    /// The walls and cabinets of `map` (its doors are openings: a closed
    /// one is seen, or remembered, as any obstacle).
    pub fn new(map: &Map) -> Self {
        let mut walls = map.walls.clone();
        walls.extend(map.cabinets.iter().flat_map(|c| c.sides));
        Self { walls }
    }

    /// Points of the walls within [`REACH_M`] of the footprint (as near as
    /// drive remembers what it saw) at `pose`
    /// (map frame) and outside the laser's `view` (rad either side), in the
    /// robot frame, [`SPACING_M`] apart. A point the footprint covers is
    /// left out: PICO stands there, the pose is a little off.
    pub fn hidden(&self, pose: Pose2, view: f32) -> Vec<Beam> {
        let frame = pose.frame();
        let radius = f64::from(REACH_M + field::HALF_DIAGONAL_M);
        let mut points = Vec::new();
        for w in &self.walls {
            let Some((t0, t1)) = within_circle(w, pose.p, radius) else {
                continue;
            };
            let d = w.b - w.a;
            let len = d.norm();
            let n = ((t1 - t0) * len / SPACING_M).ceil().max(1.0) as usize;
            for k in 0..=n {
                let t = t0 + (t1 - t0) * k as f64 / n as f64;
                let l = frame.to_local(w.a + d * t);
                let (x, y) = (l.x as f32, l.y as f32);
                let gap = field::footprint_distance(x, y);
                if gap > 0.0 && gap <= REACH_M && y.atan2(x).abs() >= view {
                    points.push(Beam {
                        x_m: x,
                        y_m: y,
                        range_m: x.hypot(y),
                        index: u32::MAX,
                    });
                }
            }
        }
        points
    }
}

/// The part of `s` (as parameters 0..1 along it) within `r` of `c`.
fn within_circle(s: &Segment, c: Vec2, r: f64) -> Option<(f64, f64)> {
    let d = s.b - s.a;
    let f = s.a - c;
    let (a, b, cc) = (d.dot(&d), 2.0 * f.dot(&d), f.dot(&f) - r * r);
    if a <= 1e-12 {
        return (cc <= 0.0).then_some((0.0, 0.0));
    }
    let disc = b * b - 4.0 * a * cc;
    if disc < 0.0 {
        return None;
    }
    let q = disc.sqrt();
    let (t0, t1) = (
        ((-b - q) / (2.0 * a)).max(0.0),
        ((-b + q) / (2.0 * a)).min(1.0),
    );
    (t0 <= t1).then_some((t0, t1))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Walls from their ends, `[ax, ay, bx, by]`.
    fn walls(segments: &[[f64; 4]]) -> KnownWalls {
        KnownWalls {
            walls: segments
                .iter()
                .map(|&[ax, ay, bx, by]| Segment::new(Vec2::new(ax, ay), Vec2::new(bx, by)))
                .collect(),
        }
    }

    #[test]
    fn only_the_walls_near_the_footprint_and_out_of_view_are_given() {
        // A wall 0.1 m behind PICO, one 0.1 m to its right (in view), one
        // 2 m away.
        let k = walls(&[
            [-0.275, -1.0, -0.275, 1.0],
            [-0.1, -0.305, 0.3, -0.305],
            [2.0, -1.0, 2.0, 1.0],
        ]);
        let p = k.hidden(Pose2::new(0.0, 0.0, 0.0), 1.95);
        assert!(!p.is_empty());
        for b in &p {
            assert!((b.x_m + 0.275).abs() < 1e-5, "only the wall behind: {b:?}");
            assert!(b.y_m.atan2(b.x_m).abs() >= 1.95);
            assert!(field::footprint_distance(b.x_m, b.y_m) <= REACH_M);
        }
        // Turned round and 0.1 m to the right: the wall behind is ahead, in
        // view; the one on the right is now beside the rear left corner.
        let p = k.hidden(Pose2::new(0.0, -0.1, std::f64::consts::PI), 1.95);
        assert!(!p.is_empty());
        assert!(
            p.iter()
                .all(|b| b.x_m < -0.17 && (b.y_m - 0.205).abs() < 1e-5),
            "{p:?}"
        );
    }

    #[test]
    fn a_wall_the_footprint_covers_is_left_out() {
        // A pose 1 cm off puts a cabinet's back inside the footprint.
        let k = walls(&[[-0.165, -0.2, -0.165, 0.2]]);
        assert!(k.hidden(Pose2::new(0.0, 0.0, 0.0), 1.95).is_empty());
    }
}
