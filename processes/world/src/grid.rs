//! A clearance grid: for every 5 cm cell, the distance to the nearest thing
//! that stands there (walls, polygons, points seen by the laser), and which
//! cells a disk of a given radius reaches or how it gets from one place to
//! another. The hospital generator checks reachability with it; the mission
//! plans its way round an obstacle on it.

use crate::geometry::{Segment, Vec2, point_in_polygon, polygon_edges};
use std::cmp::Reverse;
use std::collections::{BinaryHeap, VecDeque};

/// Grid cells are this many metres square.
pub const CELL_M: f64 = 0.05;

/// Clearance of every cell of a map's bounding box to what stands in it.
#[derive(Debug, Clone)]
pub struct Grid {
    lo: Vec2,
    nx: usize,
    ny: usize,
    /// Distance from each cell's centre to the nearest solid, m (0 inside a solid polygon).
    clearance: Vec<f64>,
}

impl Grid {
    /// The cells of the grid of `lo`..`hi` (across, up).
    fn size_for(lo: Vec2, hi: Vec2) -> (usize, usize) {
        let lo = lo - Vec2::new(CELL_M, CELL_M);
        let nx = (((hi.x - lo.x) / CELL_M).ceil() as usize + 2).max(1);
        let ny = (((hi.y - lo.y) / CELL_M).ceil() as usize + 2).max(1);
        (nx, ny)
    }

    /// The grid of `lo`..`hi` (plus a cell's margin) with the clearance to `solids`.
    pub fn new(lo: Vec2, hi: Vec2, solids: &[Segment]) -> Self {
        let (nx, ny) = Self::size_for(lo, hi);
        let lo = lo - Vec2::new(CELL_M, CELL_M);
        let mut g = Self {
            lo,
            nx,
            ny,
            clearance: vec![f64::INFINITY; nx * ny],
        };
        for s in solids {
            g.add_segment(s, f64::INFINITY);
        }
        g
    }

    fn centre(&self, i: usize) -> Vec2 {
        self.lo
            + Vec2::new(
                ((i % self.nx) as f64 + 0.5) * CELL_M,
                ((i / self.nx) as f64 + 0.5) * CELL_M,
            )
    }

    /// Every cell with its centre.
    pub fn centres(&self) -> impl Iterator<Item = (usize, Vec2)> + '_ {
        (0..self.clearance.len()).map(|i| (i, self.centre(i)))
    }

    /// The clearance of cell `i`.
    pub fn clearance(&self, i: usize) -> f64 {
        self.clearance[i]
    }

    /// The cell holding `p`, if inside the grid.
    pub fn cell(&self, p: Vec2) -> Option<usize> {
        let fx = ((p.x - self.lo.x) / CELL_M).floor();
        let fy = ((p.y - self.lo.y) / CELL_M).floor();
        (fx >= 0.0 && fy >= 0.0 && (fx as usize) < self.nx && (fy as usize) < self.ny)
            .then(|| fy as usize * self.nx + fx as usize)
    }

    /// Cells whose centre lies within `reach` of the box `lo`..`hi`.
    fn cells_near(&self, lo: Vec2, hi: Vec2, reach: f64) -> impl Iterator<Item = usize> + '_ {
        let clamp = |v: f64, n: usize| (v / CELL_M).floor().clamp(0.0, (n - 1) as f64) as usize;
        let (x0, x1) = (
            clamp(lo.x - reach - self.lo.x, self.nx),
            clamp(hi.x + reach - self.lo.x, self.nx),
        );
        let (y0, y1) = (
            clamp(lo.y - reach - self.lo.y, self.ny),
            clamp(hi.y + reach - self.lo.y, self.ny),
        );
        (y0..=y1).flat_map(move |y| (x0..=x1).map(move |x| y * self.nx + x))
    }

    /// Lowers the clearance of cells within `reach` of `s` (everywhere when
    /// `reach` is infinite).
    pub fn add_segment(&mut self, s: &Segment, reach: f64) {
        let lo = Vec2::new(s.a.x.min(s.b.x), s.a.y.min(s.b.y));
        let hi = Vec2::new(s.a.x.max(s.b.x), s.a.y.max(s.b.y));
        let reach = reach.min(((self.nx + self.ny) as f64) * CELL_M);
        let cells: Vec<usize> = self.cells_near(lo, hi, reach).collect();
        for i in cells {
            let d = s.distance(self.centre(i));
            if d < self.clearance[i] {
                self.clearance[i] = d;
            }
        }
    }

    /// Adds a solid polygon: its edges, and 0 clearance inside it.
    pub fn add_polygon(&mut self, polygon: &[Vec2], reach: f64) {
        for e in polygon_edges(polygon) {
            self.add_segment(&e, reach);
        }
        let (lo, hi) = bounds(polygon);
        let cells: Vec<usize> = self.cells_near(lo, hi, 0.0).collect();
        for i in cells {
            if point_in_polygon(self.centre(i), polygon) {
                self.clearance[i] = 0.0;
            }
        }
    }

    /// Lowers the clearance of cells within `reach` of the point `p`.
    pub fn add_point(&mut self, p: Vec2, reach: f64) {
        let cells: Vec<usize> = self.cells_near(p, p, reach).collect();
        for i in cells {
            let d = p.metric_distance(&self.centre(i));
            if d < self.clearance[i] {
                self.clearance[i] = d;
            }
        }
    }

    /// Whether a disk of `radius` moves along the straight line `a`–`b`
    /// (sampled every half cell) without coming closer to anything.
    pub fn clear_line(&self, a: Vec2, b: Vec2, radius: f64) -> bool {
        let n = (a.metric_distance(&b) / (CELL_M / 2.0)).ceil().max(1.0) as usize;
        (0..=n).all(|k| self.clearance_at(a + (b - a) * (k as f64 / n as f64)) >= radius)
    }

    /// The shortest way (8-connected cells, A*) a disk of `radius` takes
    /// from `from` to `to`, as cell centres from the first to the last;
    /// cells within `own` of `from` count as free (the robot's own place).
    /// `None` when there is none.
    pub fn path(&self, from: Vec2, to: Vec2, radius: f64, own: f64) -> Option<Vec<Vec2>> {
        let (start, goal) = (self.cell(from)?, self.cell(to)?);
        let free =
            |i: usize| self.clearance[i] >= radius || self.centre(i).metric_distance(&from) <= own;
        if !free(goal) {
            return None;
        }
        // Costs in millimetres, so that the heap orders integers.
        let h = |i: usize| (self.centre(i).metric_distance(&to) * 1000.0) as u64;
        let mut cost = vec![u64::MAX; self.clearance.len()];
        let mut came = vec![usize::MAX; self.clearance.len()];
        let mut open = BinaryHeap::new();
        cost[start] = 0;
        open.push(Reverse((h(start), start)));
        let (straight, diagonal) = ((CELL_M * 1000.0) as u64, (CELL_M * 1414.2) as u64);
        while let Some(Reverse((_, i))) = open.pop() {
            if i == goal {
                let mut way = vec![self.centre(i)];
                let mut at = i;
                while came[at] != usize::MAX {
                    at = came[at];
                    way.push(self.centre(at));
                }
                way.reverse();
                return Some(way);
            }
            let (x, y) = ((i % self.nx) as i64, (i / self.nx) as i64);
            for (dx, dy) in [
                (1, 0),
                (-1, 0),
                (0, 1),
                (0, -1),
                (1, 1),
                (1, -1),
                (-1, 1),
                (-1, -1),
            ] {
                let (nx, ny) = (x + dx, y + dy);
                if nx < 0 || ny < 0 || nx >= self.nx as i64 || ny >= self.ny as i64 {
                    continue;
                }
                let j = ny as usize * self.nx + nx as usize;
                if !free(j) {
                    continue;
                }
                let step = if dx != 0 && dy != 0 {
                    diagonal
                } else {
                    straight
                };
                let c = cost[i] + step;
                if c < cost[j] {
                    cost[j] = c;
                    came[j] = i;
                    open.push(Reverse((c + h(j), j)));
                }
            }
        }
        None
    }

    /// The clearance at `p` (0 outside the grid).
    pub fn clearance_at(&self, p: Vec2) -> f64 {
        self.cell(p).map_or(0.0, |i| self.clearance[i])
    }

    /// Every cell a disk of `radius` reaches from the cells of `from`,
    /// moving through cells that satisfy `keep` as well.
    pub fn reach(
        &self,
        from: impl IntoIterator<Item = usize>,
        radius: f64,
        keep: impl Fn(Vec2) -> bool,
    ) -> Vec<bool> {
        let free = |i: usize| self.clearance[i] >= radius && keep(self.centre(i));
        let mut seen = vec![false; self.clearance.len()];
        let mut queue = VecDeque::new();
        for i in from {
            if free(i) && !seen[i] {
                seen[i] = true;
                queue.push_back(i);
            }
        }
        while let Some(i) = queue.pop_front() {
            let (x, y) = (i % self.nx, i / self.nx);
            let mut next = Vec::with_capacity(4);
            if x > 0 {
                next.push(i - 1);
            }
            if x + 1 < self.nx {
                next.push(i + 1);
            }
            if y > 0 {
                next.push(i - self.nx);
            }
            if y + 1 < self.ny {
                next.push(i + self.nx);
            }
            for j in next {
                if !seen[j] && free(j) {
                    seen[j] = true;
                    queue.push_back(j);
                }
            }
        }
        seen
    }

    /// The cells whose centre lies within `r` of `p`.
    pub fn cells_around(&self, p: Vec2, r: f64) -> Vec<usize> {
        self.cells_near(p, p, r)
            .filter(|&i| self.centre(i).metric_distance(&p) <= r)
            .collect()
    }

    /// The cells whose centre lies inside `polygon`.
    pub fn cells_in(&self, polygon: &[Vec2]) -> Vec<usize> {
        let (lo, hi) = bounds(polygon);
        self.cells_near(lo, hi, 0.0)
            .filter(|&i| point_in_polygon(self.centre(i), polygon))
            .collect()
    }
}

/// The bounding box of points.
pub fn bounds(points: &[Vec2]) -> (Vec2, Vec2) {
    points.iter().fold(
        (
            Vec2::new(f64::INFINITY, f64::INFINITY),
            Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
        ),
        |(lo, hi), p| {
            (
                Vec2::new(lo.x.min(p.x), lo.y.min(p.y)),
                Vec2::new(hi.x.max(p.x), hi.y.max(p.y)),
            )
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn corridor(width: f64) -> Vec<Segment> {
        vec![
            Segment::new(Vec2::new(0.0, 0.0), Vec2::new(4.0, 0.0)),
            Segment::new(Vec2::new(0.0, width), Vec2::new(4.0, width)),
        ]
    }

    #[test]
    fn a_disk_passes_a_gap_wider_than_itself_and_not_a_narrower_one() {
        for (gap, passes) in [(0.7, true), (0.5, false)] {
            let mut g = Grid::new(Vec2::new(0.0, 0.0), Vec2::new(4.0, 1.6), &corridor(1.6));
            // A block across the corridor leaving `gap` at the top.
            let top = 1.6 - gap;
            let block = [
                Vec2::new(1.8, 0.0),
                Vec2::new(2.2, 0.0),
                Vec2::new(2.2, top),
                Vec2::new(1.8, top),
            ];
            g.add_polygon(&block, 1.0);
            let start = g.cells_around(Vec2::new(0.5, 0.8), 0.05);
            let seen = g.reach(start, 0.3, |_| true);
            let end = g.cell(Vec2::new(3.5, 0.8)).unwrap();
            assert_eq!(seen[end], passes, "gap {gap}");
            assert_eq!(g.clearance_at(Vec2::new(2.0, 0.1)), 0.0);
        }
    }
}
