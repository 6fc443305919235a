//! The corners localiser's heading sweep: each heading's matches and score,
//! the winning heading's consistent pairs, and the pose fitted to them.

use super::nearest::Rings;
use super::{CornersLocaliser, Fix};
use pico_world::geometry::rotate;
use pico_world::{Pose2, Vec2, wrap_angle};

/// What the corners left unmatched add to a score on their own: `cap` each,
/// over `n` corners. The rest of the score only adds to it, so once it
/// reaches `bound` (the best score so far) the heading cannot win: the
/// sweep stops matching it.
#[derive(Debug, Clone, Copy)]
struct Unmatched {
    cap: f64,
    n: f64,
    bound: f64,
}

impl Unmatched {
    /// No bound: match every corner.
    const NONE: Self = Self {
        cap: 0.0,
        n: 1.0,
        bound: f64::INFINITY,
    };

    /// Whether `unmatched` corners alone make a score of `bound` or more
    /// (the same arithmetic as the score's, so exactly).
    fn reached(&self, unmatched: usize) -> bool {
        unmatched as f64 * self.cap / self.n >= self.bound
    }
}

/// What one heading of the sweep scored.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    yaw: f64,
    score: f64,
}

impl CornersLocaliser {
    /// The seed's two steps from `around`: the heading of lowest error
    /// variance within ±`sweep`, then the position from the consistent errors.
    pub(super) fn locate(
        &self,
        seen: &[Vec2],
        around: Pose2,
        sweep: f64,
        gate: f64,
    ) -> Option<Fix> {
        if seen.len() < self.cfg.min_inliers {
            return None;
        }
        let step = self.cfg.step_rad;
        let n = (sweep / step).ceil() as i64;
        let mut best: Option<Candidate> = None;
        let mut buffers = Buffers::default();
        // The position stays: each corner can only ever match the map
        // corners of its ring about it.
        buffers.rings.fill(&self.corners, around.p, seen, gate);
        // From the centre outwards, so a tie keeps the heading nearest the prediction.
        for k in (0..=2 * n).map(|i| if i % 2 == 0 { i / 2 } else { -(i + 1) / 2 }) {
            let yaw = around.yaw + k as f64 * step;
            let at = Pose2 { p: around.p, yaw };
            let bound = best.map_or(f64::INFINITY, |b| b.score);
            let score = self.score(seen, at, gate, bound, &mut buffers);
            if best.is_none_or(|b| score < b.score) {
                best = Some(Candidate { yaw, score });
            }
        }
        let best = best?;
        if !best.score.is_finite() {
            return None;
        }
        let pose = Pose2 {
            p: around.p,
            yaw: best.yaw,
        };
        // The consistent pairs (world point, map corner) at the winning heading.
        let pairs = self.inlier_pairs(seen, pose, gate);
        if pairs.len() < self.cfg.min_inliers {
            return None;
        }
        let refined = fit(&pairs, pose);
        Some(Fix {
            pose: Pose2 {
                p: refined.p,
                yaw: wrap_angle(refined.yaw),
            },
            inliers: pairs.len(),
            used: seen.len(),
        })
    }

    /// The map corner `nearest` gives each seen corner (its index, and
    /// where `pose` puts it), and the error to it, where there is one.
    /// Stops early, with fewer, once fewer than `need` could match, or once
    /// the corners left unmatched reach `bound`. Whether it looked at every
    /// corner.
    fn matches(
        &self,
        seen: &[Vec2],
        pose: Pose2,
        need: usize,
        bound: Unmatched,
        nearest: impl Fn(usize, Vec2) -> Option<Vec2>,
        out: &mut Vec<(Vec2, Vec2)>,
    ) -> bool {
        out.clear();
        let frame = pose.frame();
        for (i, &c) in seen.iter().enumerate() {
            if out.len() + (seen.len() - i) < need || bound.reached(i - out.len()) {
                return false;
            }
            let w = frame.to_world(c);
            if let Some(m) = nearest(i, w) {
                out.push((w, m));
            }
        }
        true
    }

    /// The robust variance of the errors at `pose`: squared distances from
    /// the median error, truncated at the inlier radius, unmatched corners
    /// counting as outliers. Infinite when too few corners match, and when
    /// the unmatched corners alone show it would be `bound` or more (so it
    /// could not beat a score of `bound`). `buffers` are the caller's,
    /// reused heading after heading, their rings filled for `pose`'s position.
    fn score(
        &self,
        seen: &[Vec2],
        pose: Pose2,
        gate: f64,
        bound: f64,
        buffers: &mut Buffers,
    ) -> f64 {
        let Buffers {
            matched: m,
            errors: pairs,
            values,
            rings,
        } = buffers;
        let cap = self.cfg.inlier_m * self.cfg.inlier_m;
        let unmatched = Unmatched {
            cap,
            n: seen.len() as f64,
            bound,
        };
        let in_ring = |i: usize, w: Vec2| self.corners.nearest_in_ring(rings.of(i), w, gate);
        let all = self.matches(seen, pose, self.cfg.min_inliers, unmatched, in_ring, m);
        if !all || m.len() < self.cfg.min_inliers {
            return f64::INFINITY;
        }
        pairs.clear();
        pairs.extend(m.iter().map(|&(w, c)| c - w));
        let med = median_vec(pairs, values);
        let inliers = pairs
            .iter()
            .filter(|e| (**e - med).dot(&(**e - med)) < cap)
            .count();
        if inliers < self.cfg.min_inliers {
            return f64::INFINITY;
        }
        let sum: f64 = pairs
            .iter()
            .map(|e| (*e - med).dot(&(*e - med)).min(cap))
            .sum();
        (sum + (seen.len() - m.len()) as f64 * cap) / seen.len() as f64
    }

    fn inlier_pairs(&self, seen: &[Vec2], pose: Pose2, gate: f64) -> Vec<(Vec2, Vec2)> {
        let mut m = Vec::new();
        let within = |_, w: Vec2| self.corners.nearest_within(w, gate);
        self.matches(seen, pose, 0, Unmatched::NONE, within, &mut m);
        let errors: Vec<Vec2> = m.iter().map(|&(w, c)| c - w).collect();
        if errors.is_empty() {
            return m;
        }
        let med = median_vec(&errors, &mut Vec::new());
        let cap = self.cfg.inlier_m * self.cfg.inlier_m;
        // Back to the robot frame of `pose` for the fit.
        let frame = pose.frame();
        m.into_iter()
            .filter(|&(w, c)| ((c - w) - med).dot(&((c - w) - med)) < cap)
            .map(|(w, c)| (frame.to_local(w), c))
            .collect()
    }
}

/// The buffers of a sweep's scores, kept from heading to heading.
#[derive(Debug, Default)]
struct Buffers {
    /// Each matched corner, put into the map, and its map corner.
    matched: Vec<(Vec2, Vec2)>,
    /// The matches' errors.
    errors: Vec<Vec2>,
    /// One coordinate of the errors, for its median.
    values: Vec<f64>,
    /// The corners' rings about the sweep's position.
    rings: Rings,
}

/// The component-wise median of `v` (not empty); `values` is a buffer.
/// (Values that compare equal under `total_cmp` are the same bits, so an
/// unstable sort puts the same numbers in the middle as a stable one.)
fn median_vec(v: &[Vec2], values: &mut Vec<f64>) -> Vec2 {
    let mut med = |coordinate: fn(&Vec2) -> f64| {
        values.clear();
        values.extend(v.iter().map(coordinate));
        values.sort_unstable_by(f64::total_cmp);
        let n = values.len();
        if n % 2 == 1 {
            values[n / 2]
        } else {
            0.5 * (values[n / 2 - 1] + values[n / 2])
        }
    };
    let x = med(|p| p.x);
    Vec2::new(x, med(|p| p.y))
}

/// The pose that best maps the robot-frame points onto their map corners in
/// the least-squares sense (2-D Procrustes); `fallback` when degenerate.
fn fit(pairs: &[(Vec2, Vec2)], fallback: Pose2) -> Pose2 {
    let n = pairs.len() as f64;
    let (ls, ms) = pairs
        .iter()
        .fold((Vec2::default(), Vec2::default()), |(a, b), &(l, m)| {
            (a + l, b + m)
        });
    let (lc, mc) = (ls * (1.0 / n), ms * (1.0 / n));
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for &(l, m) in pairs {
        let (a, b) = (l - lc, m - mc);
        sxx += a.dot(&b);
        sxy += a.perp(&b);
    }
    if sxx.hypot(sxy) < 1e-9 {
        return fallback;
    }
    let yaw = sxy.atan2(sxx);
    // Keep the sweep's answer if the fit wanders off it (few, near-collinear corners).
    if wrap_angle(yaw - fallback.yaw).abs() > 0.05 {
        let p = mc - rotate(lc, fallback.yaw);
        return Pose2 {
            p,
            yaw: fallback.yaw,
        };
    }
    Pose2 {
        p: mc - rotate(lc, yaw),
        yaw,
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::corners::{CornersConfig, map_corners};
    use pico_world::Map;
    use rand::{Rng, SeedableRng};

    #[test]
    fn a_bounded_score_is_the_score_or_infinite_only_where_the_score_could_not_beat_the_bound() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../maps/hospital-2019.json");
        let map = Map::load(&path).unwrap();
        let corners = map_corners(&map);
        let loc = CornersLocaliser::new(CornersConfig::default(), &map, Vec2::new(5.0, 2.5));
        let gate = loc.cfg.wide_gate_m;
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let mut buffers = Buffers::default();
        let (mut cut, mut kept) = (0, 0);
        for _ in 0..400 {
            let truth = Pose2::new(rng.gen_range(1.0..9.0), rng.gen_range(1.0..6.0), 0.0);
            // What PICO sees: the corners in range, moved a little, some
            // missing, some that are not on the map.
            let mut seen = Vec::new();
            for &c in &corners {
                let c = truth.to_local(c);
                if c.norm() < 4.0 && rng.gen_bool(0.8) {
                    let noise = Vec2::new(rng.gen_range(-0.05..0.05), rng.gen_range(-0.05..0.05));
                    seen.push(c + noise);
                }
            }
            for _ in 0..rng.gen_range(0..4) {
                seen.push(Vec2::new(
                    rng.gen_range(-3.0..3.0),
                    rng.gen_range(-3.0..3.0),
                ));
            }
            let at = Pose2::new(
                truth.p.x + rng.gen_range(-0.3..0.3),
                truth.p.y + rng.gen_range(-0.3..0.3),
                rng.gen_range(-0.4..0.4),
            );
            buffers.rings.fill(&loc.corners, at.p, &seen, gate);
            let full = loc.score(&seen, at, gate, f64::INFINITY, &mut buffers);
            let cap = loc.cfg.inlier_m * loc.cfg.inlier_m;
            for bound in [
                full * 0.1,
                full * 0.5,
                full,
                2.0 * full,
                rng.gen_range(0.0..cap),
            ] {
                let bounded = loc.score(&seen, at, gate, bound, &mut buffers);
                if bounded.to_bits() == full.to_bits() {
                    kept += 1;
                } else {
                    assert!(
                        bounded.is_infinite() && full >= bound,
                        "{full} {bounded} {bound}"
                    );
                    cut += 1;
                }
            }
        }
        // Both happen, so the bound is tried both ways.
        assert!(cut >= 20 && kept >= 100, "cut {cut}, kept {kept}");
    }
}
