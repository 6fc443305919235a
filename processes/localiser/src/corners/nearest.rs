//! The map's corners, bucketed for the nearest-corner lookups of a search.

use pico_world::Vec2;

/// The map's corners in square cells at least as wide as the widest gate a
/// lookup uses, so that every corner within the gate of a point lies in the
/// 3 × 3 cells around it. A lookup gives exactly what a scan over all the
/// corners in order gives (the first of equally near ones), at a few
/// corners' cost instead of all of them.
#[derive(Debug, Clone)]
pub(super) struct CornerIndex {
    corners: Vec<Vec2>,
    cell_m: f64,
    origin: Vec2,
    nx: i64,
    ny: i64,
    /// Per cell, row by row, the indices of its corners in ascending order.
    cells: Vec<Vec<u32>>,
}

impl CornerIndex {
    /// Buckets `corners` in cells `cell_m` wide (at least 1 cm).
    pub(super) fn new(corners: Vec<Vec2>, cell_m: f64) -> Self {
        let cell_m = if cell_m.is_finite() {
            cell_m.max(0.01)
        } else {
            1.0
        };
        let (lo, hi) = if corners.is_empty() {
            (Vec2::zeros(), Vec2::zeros())
        } else {
            pico_world::grid::bounds(&corners)
        };
        let nx = ((hi.x - lo.x) / cell_m).floor() as i64 + 1;
        let ny = ((hi.y - lo.y) / cell_m).floor() as i64 + 1;
        let mut cells = vec![Vec::new(); (nx * ny) as usize];
        let mut index = Self {
            corners: Vec::new(),
            cell_m,
            origin: lo,
            nx,
            ny,
            cells: Vec::new(),
        };
        for (i, &c) in corners.iter().enumerate() {
            let (cx, cy) = index.cell_of(c);
            let (cx, cy) = (cx.clamp(0, nx - 1), cy.clamp(0, ny - 1));
            cells[(cy * nx + cx) as usize].push(i as u32);
        }
        index.corners = corners;
        index.cells = cells;
        index
    }

    fn cell_of(&self, p: Vec2) -> (i64, i64) {
        (
            ((p.x - self.origin.x) / self.cell_m).floor() as i64,
            ((p.y - self.origin.y) / self.cell_m).floor() as i64,
        )
    }

    /// The nearest corner closer than `gate` to `w` (squared distance below
    /// `gate²`), the first in the map's order of equally near ones.
    pub(super) fn nearest_within(&self, w: Vec2, gate: f64) -> Option<Vec2> {
        let limit = gate * gate;
        let mut best: Option<(f64, u32)> = None;
        let mut consider = |i: u32| {
            let m = self.corners[i as usize];
            let d = (m - w).dot(&(m - w));
            let better = match best {
                None => d < limit,
                Some((bd, bi)) => d < bd || (d == bd && i < bi),
            };
            if better {
                best = Some((d, i));
            }
        };
        if gate > self.cell_m {
            (0..self.corners.len() as u32).for_each(&mut consider);
        } else {
            let (cx, cy) = self.cell_of(w);
            for y in (cy - 1).max(0)..=(cy + 1).min(self.ny - 1) {
                for x in (cx - 1).max(0)..=(cx + 1).min(self.nx - 1) {
                    self.cells[(y * self.nx + x) as usize]
                        .iter()
                        .copied()
                        .for_each(&mut consider);
                }
            }
        }
        best.map(|(_, i)| self.corners[i as usize])
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use rand::{Rng, SeedableRng};

    fn linear(corners: &[Vec2], w: Vec2, gate: f64) -> Option<Vec2> {
        let mut nearest = None;
        let mut best = gate * gate;
        for &m in corners {
            let d = (m - w).dot(&(m - w));
            if d < best {
                best = d;
                nearest = Some(m);
            }
        }
        nearest
    }

    #[test]
    fn a_lookup_gives_what_a_scan_over_every_corner_gives() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        // Corners on a 5 cm lattice, so that exact ties and points on cell
        // borders happen, plus duplicates.
        let mut corners: Vec<Vec2> = (0..300)
            .map(|_| {
                Vec2::new(
                    f64::from(rng.gen_range(-40..200)) * 0.05,
                    f64::from(rng.gen_range(-20..120)) * 0.05,
                )
            })
            .collect();
        corners.extend_from_within(0..20);
        let index = CornerIndex::new(corners.clone(), 0.5);
        for _ in 0..20_000 {
            let w = Vec2::new(
                f64::from(rng.gen_range(-80..240)) * 0.025,
                f64::from(rng.gen_range(-60..160)) * 0.025,
            );
            for gate in [0.05, 0.25, 0.5, 0.9] {
                assert_eq!(
                    index.nearest_within(w, gate),
                    linear(&corners, w, gate),
                    "{w:?} {gate}"
                );
            }
        }
        assert!(
            CornerIndex::new(Vec::new(), 0.5)
                .nearest_within(Vec2::zeros(), 0.5)
                .is_none()
        );
    }
}
