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
        if gate > self.cell_m {
            return self.nearest_of(0..self.corners.len() as u32, w, gate);
        }
        let (cx, cy) = self.cell_of(w);
        let rows = (cy - 1).max(0)..=(cy + 1).min(self.ny - 1);
        let columns = (cx - 1).max(0)..=(cx + 1).min(self.nx - 1);
        let cells = rows.flat_map(|y| columns.clone().map(move |x| (y * self.nx + x) as usize));
        self.nearest_of(cells.flat_map(|c| self.cells[c].iter().copied()), w, gate)
    }

    /// [`CornerIndex::nearest_within`] among the corners of `ring` (a
    /// [`Rings`] entry for `w`'s distance from the ring's centre): the same
    /// corner, since every corner within `gate` of `w` is in it.
    pub(super) fn nearest_in_ring(&self, ring: &[u32], w: Vec2, gate: f64) -> Option<Vec2> {
        self.nearest_of(ring.iter().copied(), w, gate)
    }

    /// The nearest of the corners `candidates` closer than `gate` to `w`,
    /// the lowest index of equally near ones.
    fn nearest_of(
        &self,
        candidates: impl IntoIterator<Item = u32>,
        w: Vec2,
        gate: f64,
    ) -> Option<Vec2> {
        let limit = gate * gate;
        let mut best: Option<(f64, u32)> = None;
        for i in candidates {
            let m = self.corners[i as usize];
            let d = (m - w).dot(&(m - w));
            let better = match best {
                None => d < limit,
                Some((bd, bi)) => d < bd || (d == bd && i < bi),
            };
            if better {
                best = Some((d, i));
            }
        }
        best.map(|(_, i)| self.corners[i as usize])
    }
}

/// How much farther than the gate a ring reaches on each side: rounding in
/// turning a point about the centre moves it by far less, m.
const RING_SLACK_M: f64 = 1e-6;

/// For each of a scan's corners, the map corners it can come within a gate
/// of while the pose turns about one position: those whose distance from
/// the position is within the gate of the corner's range. A heading sweep
/// looks only at these, whatever the heading.
#[derive(Debug, Default)]
pub(super) struct Rings {
    indices: Vec<u32>,
    /// Where each corner's ring ends in `indices`.
    ends: Vec<usize>,
    /// Each map corner's squared distance from the centre.
    dist2: Vec<f64>,
}

impl Rings {
    /// The rings of the robot-frame corners `seen` about `centre`.
    pub(super) fn fill(&mut self, index: &CornerIndex, centre: Vec2, seen: &[Vec2], gate: f64) {
        self.indices.clear();
        self.ends.clear();
        self.dist2.clear();
        let dist2 = index.corners.iter().map(|m| (m - centre).norm_squared());
        self.dist2.extend(dist2);
        for c in seen {
            let r = c.norm();
            let lo = (r - gate - RING_SLACK_M).max(0.0);
            let hi = r + gate + RING_SLACK_M;
            let ring = (lo * lo)..=(hi * hi);
            let within = self
                .dist2
                .iter()
                .enumerate()
                .filter(|(_, d2)| ring.contains(d2));
            self.indices.extend(within.map(|(i, _)| i as u32));
            self.ends.push(self.indices.len());
        }
    }

    /// The ring of the `k`-th corner.
    pub(super) fn of(&self, k: usize) -> &[u32] {
        let start = if k == 0 { 0 } else { self.ends[k - 1] };
        &self.indices[start..self.ends[k]]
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

    /// `n` corners on a 5 cm lattice, so that exact ties and points on cell
    /// borders happen, and 20 of them again.
    fn lattice(rng: &mut impl Rng, n: usize) -> Vec<Vec2> {
        let mut corners: Vec<Vec2> = (0..n)
            .map(|_| {
                Vec2::new(
                    f64::from(rng.gen_range(-40..200)) * 0.05,
                    f64::from(rng.gen_range(-20..120)) * 0.05,
                )
            })
            .collect();
        corners.extend_from_within(0..20);
        corners
    }

    #[test]
    fn a_lookup_gives_what_a_scan_over_every_corner_gives() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let corners = lattice(&mut rng, 300);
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

    #[test]
    fn a_ring_holds_every_corner_a_turning_point_can_match() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(8);
        let corners = lattice(&mut rng, 200);
        let index = CornerIndex::new(corners.clone(), 0.5);
        let (mut rings, mut matched) = (Rings::default(), 0);
        for _ in 0..200 {
            let centre = Vec2::new(rng.gen_range(-1.0..9.0), rng.gen_range(-1.0..5.0));
            let seen: Vec<Vec2> = (0..8)
                .map(|_| Vec2::new(rng.gen_range(-5.0..5.0), rng.gen_range(-5.0..5.0)))
                .collect();
            for gate in [0.05, 0.25, 0.5] {
                rings.fill(&index, centre, &seen, gate);
                for _ in 0..50 {
                    let frame =
                        pico_world::Pose2::new(centre.x, centre.y, rng.gen_range(-4.0..4.0))
                            .frame();
                    for (k, &c) in seen.iter().enumerate() {
                        let w = frame.to_world(c);
                        let want = index.nearest_within(w, gate);
                        matched += usize::from(want.is_some());
                        assert_eq!(
                            index.nearest_in_ring(rings.of(k), w, gate),
                            want,
                            "{w:?} {gate}"
                        );
                    }
                }
            }
        }
        assert!(matched > 1000, "{matched}");
    }
}
