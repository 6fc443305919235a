//! Detection, the seed's wall-finding algorithm, on the conditioned scan:
//!
//! 1. split the scan into global segments at range jumps (an adaptive
//!    breakpoint test) and at stretches of filtered beams;
//! 2. split each recursively: the line through its end points, the point of
//!    largest perpendicular distance, split there while it exceeds the limit;
//!    then merge neighbours that turned out collinear;
//! 3. fit each part with RANSAC scored as the seed says — inliers within `t`
//!    score `(t − d)/t`, summed and divided by the part's points — so stray
//!    points across dead angles do not skew the wall, then refine the line on
//!    the inliers by least squares;
//! 4. correct the end points: neighbouring lines are intersected so corners
//!    land on the real walls; classify those corners convex or concave;
//! 5. count dead spots (occluded stretches) and report gaps between wall ends
//!    wide enough to be doorways.
//!
//! [`Detector::detect`] is pure (its random source is seeded per tick);
//! [`io`] runs it as the `pico-detection` process; [`svg`] draws one scan.

pub mod fit;
pub mod io;
pub mod svg;

use fit::{Line, P2};
use pico_ipc_types::{
    ConditionedScan, Corner, CornerKind, Features, Gap, MAX_CORNERS, MAX_GAPS, MAX_SEGMENTS,
    Segment,
};
use rand::SeedableRng;
use serde::Deserialize;

/// Detection's parameters (`config/detection.toml`); every default is documented
/// in `config/README.md`.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields, default)]
pub struct DetectionConfig {
    /// Breakpoint test: the angle λ of the adaptive breakpoint detector, degrees.
    pub breakpoint_lambda_deg: f32,
    /// Breakpoint test: the range noise allowance added to the threshold, m.
    pub breakpoint_noise_m: f32,
    /// More than this many filtered beams in a row split a global segment.
    pub max_missing_beams: u32,
    /// Recursive split: split while a point lies farther than this from the chord, m.
    pub split_distance_m: f32,
    /// Parts with fewer points are dropped.
    pub min_points: usize,
    /// RANSAC iterations per part.
    pub ransac_iterations: u32,
    /// RANSAC inlier threshold `t`, m.
    pub ransac_threshold_m: f32,
    /// RANSAC stops once a line scores this (1.0 = always run every iteration).
    pub ransac_good_enough: f32,
    /// Neighbouring parts within this angle (degrees) and offset are merged.
    pub merge_angle_deg: f32,
    /// Offset allowed for merging, m.
    pub merge_distance_m: f32,
    /// Segments shorter than this are not reported, m.
    pub min_length_m: f32,
    /// Neighbouring lines meeting at more than this angle (degrees) form a corner.
    pub corner_min_angle_deg: f32,
    /// A corner lies at most this far from both segments' ends, m.
    pub corner_max_offset_m: f32,
    /// Narrowest opening reported as a doorway gap, m.
    pub gap_min_m: f32,
    /// Widest opening reported as a doorway gap, m.
    pub gap_max_m: f32,
    /// Seed of the RANSAC random source (combined with the tick).
    pub seed: u64,
}

impl pico_harness::config::Bounded for DetectionConfig {
    fn ranges() -> Vec<pico_harness::config::Range> {
        use pico_harness::config::range;
        vec![
            range("breakpoint-lambda-deg", 0.1, 89.0),
            range("breakpoint-noise-m", 0.0, 0.5),
            range("max-missing-beams", 0.0, 100.0),
            range("split-distance-m", 0.001, 1.0),
            range("min-points", 2.0, 1000.0),
            range("ransac-iterations", 1.0, 10000.0),
            range("ransac-threshold-m", 0.001, 0.5),
            range("ransac-good-enough", 0.0, 1.0),
            range("merge-angle-deg", 0.0, 45.0),
            range("merge-distance-m", 0.0, 1.0),
            range("min-length-m", 0.0, 10.0),
            range("corner-min-angle-deg", 0.0, 180.0),
            range("corner-max-offset-m", 0.0, 2.0),
            range("gap-min-m", 0.0, 10.0),
            range("gap-max-m", 0.0, 20.0),
            range("seed", 0.0, 9.2e+18),
        ]
    }
}

impl Default for DetectionConfig {
    fn default() -> Self {
        Self {
            breakpoint_lambda_deg: 10.0,
            breakpoint_noise_m: 0.03,
            max_missing_beams: 2,
            split_distance_m: 0.04,
            min_points: 6,
            ransac_iterations: 30,
            ransac_threshold_m: 0.02,
            ransac_good_enough: 0.6,
            merge_angle_deg: 4.0,
            merge_distance_m: 0.03,
            min_length_m: 0.1,
            corner_min_angle_deg: 30.0,
            corner_max_offset_m: 0.15,
            gap_min_m: 0.5,
            gap_max_m: 1.5,
            seed: 1,
        }
    }
}

/// Up to this many missing beams, the breakpoint test's sines are kept
/// for the scan.
const SINES_KEPT: u32 = 16;

/// A fitted part of the scan.
#[derive(Debug, Clone, Copy)]
struct Part {
    /// First and last point (indices into the point list).
    first: usize,
    last: usize,
    line: Line,
    start: P2,
    end: P2,
    inliers: u32,
    score: f32,
    global: usize,
}

/// An edge point a doorway can end at, with the side(s) of it in beam order
/// where the scan sees past it.
#[derive(Debug, Clone, Copy)]
struct Edge {
    p: P2,
    index: u32,
    /// The scan sees past it towards higher beam indices (a doorway may start here).
    open_after: bool,
    /// The scan sees past it towards lower beam indices (a doorway may end here).
    open_before: bool,
}

/// The wall finder, with scratch space reused between scans.
#[derive(Debug, Clone)]
pub struct Detector {
    cfg: DetectionConfig,
    points: Vec<P2>,
    index: Vec<u32>,
    ranges: Vec<f32>,
}

impl Detector {
    /// A detector with `cfg`.
    pub fn new(cfg: DetectionConfig) -> Self {
        Self {
            cfg,
            points: Vec::with_capacity(1000),
            index: Vec::with_capacity(1000),
            ranges: Vec::with_capacity(1000),
        }
    }

    /// The parameters.
    pub fn config(&self) -> &DetectionConfig {
        &self.cfg
    }

    /// Finds walls, corners, dead spots and gaps in one conditioned scan.
    pub fn detect(&mut self, scan: &ConditionedScan, out: &mut Features) {
        *out = Features::new(scan.header);
        let cfg = self.cfg.clone();
        self.points.clear();
        self.index.clear();
        self.ranges.clear();
        for b in scan.beams() {
            if b.x_m.is_finite() && b.y_m.is_finite() && b.range_m.is_finite() && b.range_m > 0.0 {
                self.points.push(P2::new(b.x_m, b.y_m));
                self.index.push(b.index);
                self.ranges.push(b.range_m);
            }
        }
        let inc = if scan.angle_increment_rad.is_finite() && scan.angle_increment_rad > 0.0 {
            scan.angle_increment_rad
        } else {
            4.0 / 999.0
        };
        let globals = self.global_segments(inc);
        let mut rng = rand_pcg::Pcg32::seed_from_u64(
            cfg.seed ^ scan.header.tick.wrapping_mul(0x9e37_79b9_7f4a_7c15),
        );
        let mut parts: Vec<Part> = Vec::new();
        let mut dead_spots = 0u32;
        for (g, &(a, b)) in globals.iter().enumerate() {
            if g > 0 {
                let prev_end = globals[g - 1].1;
                if (self.ranges[a] - self.ranges[prev_end]).abs() > 0.3 {
                    dead_spots += 1;
                }
            }
            if b + 1 - a < cfg.min_points {
                continue;
            }
            let mut ranges = Vec::new();
            fit::split(
                &self.points,
                a,
                b,
                cfg.split_distance_m,
                cfg.min_points,
                &mut ranges,
            );
            let mut local: Vec<Part> = ranges
                .into_iter()
                .filter_map(|(f, l)| self.fit_part(f, l, g, &mut rng))
                .collect();
            self.merge(&mut local, &mut rng);
            parts.extend(local);
        }
        out.dead_spots = dead_spots;
        // Corners between neighbours of one global segment; end points corrected.
        let mut corners: Vec<Corner> = Vec::new();
        for i in 1..parts.len() {
            let (pa, pb) = (parts[i - 1], parts[i]);
            if pa.global != pb.global {
                continue;
            }
            let angle = pa.line.angle_to(&pb.line);
            if angle < cfg.corner_min_angle_deg.to_radians() {
                continue;
            }
            let Some(c) = pa.line.intersect(&pb.line) else {
                continue;
            };
            if c.metric_distance(&pa.end) > cfg.corner_max_offset_m
                || c.metric_distance(&pb.start) > cfg.corner_max_offset_m
            {
                continue;
            }
            parts[i - 1].end = c;
            parts[i].start = c;
            let d1 = pa.end - pa.start;
            let d2 = pb.end - pb.start;
            let kind = if d1.perp(&d2) > 0.0 {
                CornerKind::Concave
            } else {
                CornerKind::Convex
            };
            if corners.len() < MAX_CORNERS {
                corners.push(Corner {
                    x_m: c.x,
                    y_m: c.y,
                    kind_raw: kind.raw(),
                    segment: 0,
                });
            }
        }
        // Segments, with the index of their first one for the corners.
        let mut emitted = 0usize;
        let mut corner_i = 0usize;
        for (i, p) in parts.iter().enumerate() {
            let len = p.start.metric_distance(&p.end);
            if len < cfg.min_length_m || emitted >= MAX_SEGMENTS {
                continue;
            }
            out.segments[emitted] = Segment {
                x0_m: p.start.x,
                y0_m: p.start.y,
                x1_m: p.end.x,
                y1_m: p.end.y,
                inliers: p.inliers,
                score: p.score,
            };
            // The corner at this segment's end (if any) refers to it.
            if corner_i < corners.len() && i + 1 < parts.len() && parts[i + 1].start == p.end {
                corners[corner_i].segment = emitted as u32;
                corner_i += 1;
            }
            emitted += 1;
        }
        out.segment_count = emitted as u32;
        for (k, c) in corners.iter().enumerate() {
            out.corners[k] = *c;
        }
        out.corner_count = corners.len() as u32;
        let gaps = self.gaps(&globals, &parts);
        for (k, g) in gaps.iter().take(MAX_GAPS).enumerate() {
            out.gaps[k] = *g;
        }
        out.gap_count = gaps.len().min(MAX_GAPS) as u32;
    }

    /// Splits the point list at breakpoints: (first, last) index pairs.
    fn global_segments(&self, inc: f32) -> Vec<(usize, usize)> {
        let cfg = &self.cfg;
        let lambda = cfg.breakpoint_lambda_deg.to_radians();
        let mut out = Vec::new();
        if self.points.is_empty() {
            return out;
        }
        // The breakpoint distance's two sines depend only on the beams
        // between the points: worked out once a scan for the few counts that
        // are not a break anyway.
        let sines = |missing: u32| {
            let dphi = missing as f32 * inc;
            (dphi.sin(), (lambda - dphi).max(1e-3).sin())
        };
        let most = cfg.max_missing_beams.saturating_add(1);
        let known: Vec<(f32, f32)> = (0..=most.min(SINES_KEPT)).map(sines).collect();
        let mut start = 0usize;
        for i in 1..self.points.len() {
            let missing = self.index[i].saturating_sub(self.index[i - 1]);
            let broken = missing > most || {
                let (near, far) = known
                    .get(missing as usize)
                    .copied()
                    .unwrap_or_else(|| sines(missing));
                let r = self.ranges[i - 1].min(self.ranges[i]);
                let dmax = r * near / far + cfg.breakpoint_noise_m;
                self.points[i].metric_distance(&self.points[i - 1]) > dmax
            };
            if broken {
                out.push((start, i - 1));
                start = i;
            }
        }
        out.push((start, self.points.len() - 1));
        out
    }

    fn fit_part(
        &self,
        first: usize,
        last: usize,
        global: usize,
        rng: &mut rand_pcg::Pcg32,
    ) -> Option<Part> {
        let cfg = &self.cfg;
        let pts = &self.points[first..=last];
        let (line, score) = fit::ransac(
            pts,
            cfg.ransac_iterations,
            cfg.ransac_threshold_m,
            cfg.ransac_good_enough,
            rng,
        )?;
        let inl: Vec<P2> = pts
            .iter()
            .copied()
            .filter(|p| line.distance(*p) <= cfg.ransac_threshold_m)
            .collect();
        if inl.len() < cfg.min_points.min(pts.len()).max(2) {
            return None;
        }
        let line = Line::fit(&inl).unwrap_or(line);
        let start = line.project(inl[0]);
        let end = line.project(inl[inl.len() - 1]);
        Some(Part {
            first,
            last,
            line,
            start,
            end,
            inliers: inl.len() as u32,
            score,
            global,
        })
    }

    /// Merges neighbouring parts that are collinear (the "merge" of split-and-merge).
    fn merge(&self, parts: &mut Vec<Part>, rng: &mut rand_pcg::Pcg32) {
        let cfg = &self.cfg;
        let mut i = 1;
        while i < parts.len() {
            let (a, b) = (parts[i - 1], parts[i]);
            let collinear = a.line.angle_to(&b.line) < cfg.merge_angle_deg.to_radians()
                && a.line.distance(b.start) < cfg.merge_distance_m
                && a.line.distance(b.end) < cfg.merge_distance_m;
            if collinear && let Some(m) = self.fit_part(a.first, b.last, a.global, rng) {
                parts[i - 1] = m;
                parts.remove(i);
                continue;
            }
            i += 1;
        }
    }

    /// Doorway gaps: two edge points (wall ends at a range jump, or convex
    /// corners) whose distance is doorway-like, with everything seen between
    /// them lying well behind the line joining them (the robot looks through).
    fn gaps(&self, globals: &[(usize, usize)], parts: &[Part]) -> Vec<Gap> {
        let cfg = &self.cfg;
        let mut edges: Vec<Edge> = Vec::new();
        // Globals that produced walls; the scraps between them (points seen at
        // grazing angles, strays) neither bound nor block an opening here.
        let fitted: Vec<usize> = (0..globals.len())
            .filter(|g| parts.iter().any(|p| p.global == *g))
            .collect();
        let recedes = |near: usize, far: usize| {
            self.ranges[far] > self.ranges[near] + 0.2
                || self.index[near].abs_diff(self.index[far]) > cfg.max_missing_beams + 1
        };
        for (k, &g) in fitted.iter().enumerate() {
            let (ga, gb) = globals[g];
            let open_before = k == 0 || recedes(ga, globals[fitted[k - 1]].1);
            let open_after = k + 1 == fitted.len() || recedes(gb, globals[fitted[k + 1]].0);
            let owned: Vec<&Part> = parts.iter().filter(|p| p.global == g).collect();
            // A wall end where the next point seen lies farther (or is missing).
            if let Some(p) = owned.first()
                && open_before
            {
                edges.push(Edge {
                    p: p.start,
                    index: self.index[p.first],
                    open_after: false,
                    open_before: true,
                });
            }
            if let Some(p) = owned.last()
                && open_after
            {
                edges.push(Edge {
                    p: p.end,
                    index: self.index[p.last],
                    open_after: true,
                    open_before: false,
                });
            }
            // A convex corner (a door post seen with the corridor wall behind
            // it) may bound an opening on either side.
            for w in owned.windows(2) {
                let d1 = w[0].end - w[0].start;
                let d2 = w[1].end - w[1].start;
                if w[0].end == w[1].start && d1.perp(&d2) < 0.0 {
                    edges.push(Edge {
                        p: w[0].end,
                        index: self.index[w[0].last],
                        open_after: true,
                        open_before: true,
                    });
                }
            }
        }
        edges.sort_by_key(|e| e.index);
        // For every edge that can end a doorway, the nearest edge before it
        // that can start one, at a doorway's width, with the robot looking
        // through between them.
        let mut gaps: Vec<Gap> = Vec::new();
        for j in 0..edges.len() {
            let b = edges[j];
            if !b.open_before {
                continue;
            }
            for i in (0..j).rev() {
                let a = edges[i];
                if b.index.saturating_sub(a.index) > 500 {
                    break;
                }
                let w = a.p.metric_distance(&b.p);
                if !a.open_after
                    || !(cfg.gap_min_m..=cfg.gap_max_m).contains(&w)
                    || b.index <= a.index + 1
                {
                    continue;
                }
                if self.behind(a, b) {
                    // Nested openings (a doorway, and the corridor's section
                    // seen through it) are all reported.
                    gaps.push(Gap {
                        x0_m: a.p.x,
                        y0_m: a.p.y,
                        x1_m: b.p.x,
                        y1_m: b.p.y,
                    });
                    break;
                }
            }
        }
        gaps
    }

    /// Whether the robot looks through the opening between edges `a` and `b`:
    /// nothing seen between them lies in front of the line `ab`, and something
    /// lies well behind it (or nothing returns at all).
    fn behind(&self, a: Edge, b: Edge) -> bool {
        let line = Line::through(a.p, b.p);
        let lo = self.index.partition_point(|&i| i <= a.index);
        let hi = self.index.partition_point(|&i| i < b.index);
        let mut through = hi <= lo || self.index[lo..hi].len() + 2 < (b.index - a.index) as usize;
        for &p in &self.points[lo..hi] {
            if let Some(t) = line.ray_hit(p) {
                if p.norm() < t - 0.03 {
                    return false;
                }
                through |= p.norm() > t + 0.3;
            }
        }
        through
    }
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod range_tests;
