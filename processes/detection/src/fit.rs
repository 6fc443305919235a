//! Lines in the robot frame: recursive splitting, RANSAC and least squares.

use rand::Rng;
/// A point in the robot frame: nalgebra's `Vector2<f32>` (f32, as the
/// samples carry it).
pub type P2 = nalgebra::Vector2<f32>;

/// A line `n · p = c` with unit normal `n`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line {
    /// Unit normal.
    pub n: P2,
    /// Offset.
    pub c: f32,
}

impl Line {
    /// The line through two distinct points.
    pub fn through(a: P2, b: P2) -> Self {
        let d = b - a;
        let len = d.norm().max(1e-9);
        let n = P2::new(-d.y / len, d.x / len);
        Self { n, c: n.dot(&a) }
    }

    /// Perpendicular distance of `p`.
    pub fn distance(&self, p: P2) -> f32 {
        (self.n.dot(&p) - self.c).abs()
    }

    /// The foot of the perpendicular from `p`.
    pub fn project(&self, p: P2) -> P2 {
        p - self.n * (self.n.dot(&p) - self.c)
    }

    /// The angle between the two lines, in [0, π/2].
    pub fn angle_to(&self, o: &Line) -> f32 {
        self.n.dot(&o.n).abs().min(1.0).acos()
    }

    /// Where the two lines meet (none when parallel).
    pub fn intersect(&self, o: &Line) -> Option<P2> {
        let det = self.n.x * o.n.y - self.n.y * o.n.x;
        if det.abs() < 1e-6 {
            return None;
        }
        Some(P2::new(
            (self.c * o.n.y - self.n.y * o.c) / det,
            (self.n.x * o.c - self.c * o.n.x) / det,
        ))
    }

    /// Distance from the origin, along the ray towards `p`, to this line.
    pub fn ray_hit(&self, p: P2) -> Option<f32> {
        let len = p.norm();
        if len < 1e-6 {
            return None;
        }
        let d = p * (1.0 / len);
        let denom = self.n.dot(&d);
        if denom.abs() < 1e-6 {
            return None;
        }
        let t = self.c / denom;
        (t > 0.0).then_some(t)
    }

    /// The total-least-squares line through `pts` (at least two).
    pub fn fit(pts: &[P2]) -> Option<Line> {
        if pts.len() < 2 {
            return None;
        }
        let n = pts.len() as f32;
        let (mut mx, mut my) = (0.0f32, 0.0f32);
        for p in pts {
            mx += p.x;
            my += p.y;
        }
        mx /= n;
        my /= n;
        let (mut sxx, mut syy, mut sxy) = (0.0f32, 0.0f32, 0.0f32);
        for p in pts {
            let (dx, dy) = (p.x - mx, p.y - my);
            sxx += dx * dx;
            syy += dy * dy;
            sxy += dx * dy;
        }
        // Direction of largest spread; the normal is perpendicular to it.
        let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
        let nrm = P2::new(-theta.sin(), theta.cos());
        let line = Line {
            n: nrm,
            c: nrm.dot(&P2::new(mx, my)),
        };
        (line.n.x.is_finite() && line.n.y.is_finite() && line.c.is_finite()).then_some(line)
    }
}

/// Recursive split (the seed's step 3): appends (first, last) ranges of
/// `pts[a..=b]` whose points all lie within `limit` of their chord.
pub fn split(
    pts: &[P2],
    a: usize,
    b: usize,
    limit: f32,
    min_points: usize,
    out: &mut Vec<(usize, usize)>,
) {
    if b <= a + 1 {
        if b + 1 - a >= min_points {
            out.push((a, b));
        }
        return;
    }
    let chord = Line::through(pts[a], pts[b]);
    let (mut worst, mut at) = (0.0f32, a);
    for (k, p) in pts.iter().enumerate().take(b).skip(a + 1) {
        let d = chord.distance(*p);
        if d > worst {
            worst = d;
            at = k;
        }
    }
    if worst > limit && at > a && at < b {
        split(pts, a, at, limit, min_points, out);
        split(pts, at, b, limit, min_points, out);
    } else if b + 1 - a >= min_points {
        out.push((a, b));
    }
}

/// RANSAC with the seed's score: pairs of points propose a line; each point
/// within `t` scores `(t − d)/t`; the sum divided by the number of points is
/// the line's score; the best line wins. The search stops early once a line
/// scores `good_enough` (the inliers are then refined by least squares anyway).
/// `None` for fewer than two points.
pub fn ransac(
    pts: &[P2],
    iterations: u32,
    t: f32,
    good_enough: f32,
    rng: &mut impl Rng,
) -> Option<(Line, f32)> {
    if pts.len() < 2 {
        return None;
    }
    let score = |l: &Line| {
        let s: f32 = pts
            .iter()
            .map(|p| l.distance(*p))
            .filter(|&d| d <= t)
            .map(|d| (t - d) / t)
            .sum();
        s / pts.len() as f32
    };
    // The chord between the ends is always a candidate, so small parts are
    // fitted deterministically well.
    let mut best = Line::through(pts[0], pts[pts.len() - 1]);
    let mut best_score = score(&best);
    for _ in 0..iterations {
        if best_score >= good_enough {
            break;
        }
        let i = rng.gen_range(0..pts.len());
        let j = rng.gen_range(0..pts.len());
        if i == j || pts[i].metric_distance(&pts[j]) < 1e-4 {
            continue;
        }
        let l = Line::through(pts[i], pts[j]);
        let s = score(&l);
        if s > best_score {
            best = l;
            best_score = s;
        }
    }
    Some((best, best_score))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn split_finds_the_corner_of_an_l() {
        let mut pts: Vec<P2> = (0..20).map(|i| P2::new(i as f32 * 0.05, 1.0)).collect();
        pts.extend((1..20).map(|i| P2::new(0.95, 1.0 + i as f32 * 0.05)));
        let mut out = Vec::new();
        split(&pts, 0, pts.len() - 1, 0.03, 4, &mut out);
        assert_eq!(out, vec![(0, 19), (19, 38)]);
    }

    #[test]
    fn ransac_ignores_stray_points() {
        let mut pts: Vec<P2> = (0..30).map(|i| P2::new(i as f32 * 0.05, 2.0)).collect();
        pts[10] = P2::new(0.5, 1.2);
        pts[20] = P2::new(1.0, 1.5);
        let mut rng = rand_pcg::Pcg32::seed_from_u64(1);
        let (line, score) = ransac(&pts, 30, 0.02, 1.0, &mut rng).unwrap();
        assert!(line.distance(P2::new(3.0, 2.0)) < 1e-4);
        assert!(score > 0.9);
    }

    #[test]
    fn lines_intersect_and_measure_angles() {
        let a = Line::through(P2::new(0.0, 1.0), P2::new(1.0, 1.0));
        let b = Line::through(P2::new(2.0, 0.0), P2::new(2.0, 3.0));
        let c = a.intersect(&b).unwrap();
        assert!(c.metric_distance(&P2::new(2.0, 1.0)) < 1e-5);
        assert!((a.angle_to(&b) - std::f32::consts::FRAC_PI_2).abs() < 1e-4);
        assert!(a.angle_to(&a) < 1e-3);
        let fit = Line::fit(&[P2::new(0.0, 0.0), P2::new(1.0, 1.0), P2::new(2.0, 2.0)]).unwrap();
        assert!(fit.distance(P2::new(5.0, 5.0)) < 1e-4);
    }
}
