//! Plane geometry in metres: points, segments, rays, circles, polygons.

use nalgebra::{Isometry2, Point2, UnitComplex, Vector2};
use std::ops::Mul;

/// A point or vector in the plane, in metres: nalgebra's `Vector2<f64>`.
///
/// Positions are kept as vectors from the frame's origin rather than as
/// `Point2`, so that a position and a step add without conversions; a pose
/// ([`Pose2`]) moves them as points.
pub type Vec2 = Vector2<f64>;

/// Whether both coordinates of `v` are finite.
pub fn finite_vec(v: Vec2) -> bool {
    v.x.is_finite() && v.y.is_finite()
}

/// `v` rotated counter-clockwise by `a` radians.
pub fn rotate(v: Vec2, a: f64) -> Vec2 {
    UnitComplex::new(a) * v
}

/// A pose in the plane: position and heading.
///
/// The heading is kept as an angle (what the samples and the logs carry);
/// composition and inversion go through nalgebra's [`Isometry2`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose2 {
    /// Position.
    pub p: Vec2,
    /// Heading in radians, counter-clockwise from +x.
    pub yaw: f64,
}

impl Pose2 {
    /// The pose (x, y, yaw).
    pub const fn new(x: f64, y: f64, yaw: f64) -> Self {
        Self {
            p: Vec2::new(x, y),
            yaw,
        }
    }
    /// The pose as a rigid transform from its frame to the parent frame.
    pub fn isometry(&self) -> Isometry2<f64> {
        Isometry2::new(self.p, self.yaw)
    }
    /// The pose a rigid transform puts its frame at (heading in (-π, π]).
    pub fn from_isometry(m: &Isometry2<f64>) -> Self {
        Self {
            p: m.translation.vector,
            yaw: m.rotation.angle(),
        }
    }
    /// The parent frame's pose seen from this pose's frame.
    pub fn inverse(&self) -> Self {
        Self::from_isometry(&self.isometry().inverse())
    }
    /// The motion from this pose to `later`, in this pose's frame: the delta
    /// with `self * delta == later` (an odometry step).
    pub fn delta_to(&self, later: &Pose2) -> Self {
        Self::from_isometry(&(self.isometry().inverse() * later.isometry()))
    }
    /// A point given in this pose's frame, expressed in the parent frame.
    pub fn to_world(&self, local: Vec2) -> Vec2 {
        self.frame().to_world(local)
    }
    /// A parent-frame point expressed in this pose's frame.
    pub fn to_local(&self, world: Vec2) -> Vec2 {
        self.frame().to_local(world)
    }
    /// The pose's frame, its heading's sine and cosine computed once: for
    /// moving many points into or out of it (the same arithmetic as
    /// [`Pose2::to_world`] and [`Pose2::to_local`], point by point).
    pub fn frame(&self) -> Frame {
        Frame(self.isometry())
    }
}

/// Whether a robot at `here`, going along a route through `p` and on to
/// `q`, has passed `p`: within `radius` of it, or beyond it on the way to
/// `q` (not past `q`) and within `radius` of that way. The mission moves on
/// to a route's next point, and drive leaves a point behind, by this rule.
pub fn passed(here: Vec2, p: Vec2, q: Option<Vec2>, radius: f64) -> bool {
    if here.metric_distance(&p) < radius {
        return true;
    }
    let Some(q) = q else {
        return false;
    };
    let way = q - p;
    let len = way.norm();
    if len < 1e-9 {
        return false;
    }
    let along = (here - p).dot(&way) / len;
    let across = (here - p).perp(&way).abs() / len;
    along > 0.0 && along < len && across < radius
}

/// A pose's frame as a rigid transform, ready to move points ([`Pose2::frame`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame(Isometry2<f64>);

impl Frame {
    /// A point given in this frame, expressed in the parent frame.
    pub fn to_world(&self, local: Vec2) -> Vec2 {
        self.0.transform_point(&Point2::from(local)).coords
    }
    /// A parent-frame point expressed in this frame.
    pub fn to_local(&self, world: Vec2) -> Vec2 {
        self.0.inverse_transform_point(&Point2::from(world)).coords
    }
}

/// Composition: `a * b` is the pose `b`, given in `a`'s frame, in `a`'s
/// parent frame.
impl Mul for Pose2 {
    type Output = Pose2;
    fn mul(self, b: Pose2) -> Pose2 {
        Pose2::from_isometry(&(self.isometry() * b.isometry()))
    }
}

/// Wraps an angle to (-π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let mut r = a.rem_euclid(two_pi);
    if r > std::f64::consts::PI {
        r -= two_pi;
    }
    r
}

/// A line segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// One end.
    pub a: Vec2,
    /// The other end.
    pub b: Vec2,
}

impl Segment {
    /// The segment from `a` to `b`.
    pub const fn new(a: Vec2, b: Vec2) -> Self {
        Self { a, b }
    }
    /// Length.
    pub fn length(&self) -> f64 {
        self.a.metric_distance(&self.b)
    }
    /// The closest point of the segment to `p`.
    pub fn closest(&self, p: Vec2) -> Vec2 {
        let d = self.b - self.a;
        let len2 = d.dot(&d);
        if len2 <= f64::EPSILON {
            return self.a;
        }
        let t = ((p - self.a).dot(&d) / len2).clamp(0.0, 1.0);
        self.a + d * t
    }
    /// Distance from `p` to the segment.
    pub fn distance(&self, p: Vec2) -> f64 {
        self.closest(p).metric_distance(&p)
    }
    /// Whether the two segments touch or cross.
    pub fn intersects(&self, o: &Segment) -> bool {
        let d1 = orient(o.a, o.b, self.a);
        let d2 = orient(o.a, o.b, self.b);
        let d3 = orient(self.a, self.b, o.a);
        let d4 = orient(self.a, self.b, o.b);
        if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
            && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
        {
            return true;
        }
        (d1 == 0.0 && on_segment(o, self.a))
            || (d2 == 0.0 && on_segment(o, self.b))
            || (d3 == 0.0 && on_segment(self, o.a))
            || (d4 == 0.0 && on_segment(self, o.b))
    }
    /// The shortest distance between the two segments (0 when they touch).
    pub fn distance_to(&self, o: &Segment) -> f64 {
        if self.intersects(o) {
            return 0.0;
        }
        self.distance(o.a)
            .min(self.distance(o.b))
            .min(o.distance(self.a))
            .min(o.distance(self.b))
    }
    /// Distance along the ray `origin + t·dir` (`dir` a unit vector) to this
    /// segment, if the ray hits it at t ≥ 0.
    pub fn ray_hit(&self, origin: Vec2, dir: Vec2) -> Option<f64> {
        let e = self.b - self.a;
        let denom = dir.perp(&e);
        if denom.abs() < 1e-12 {
            return None;
        }
        let w = self.a - origin;
        let t = w.perp(&e) / denom;
        let u = w.perp(&dir) / denom;
        (t >= 0.0 && (-1e-9..=1.0 + 1e-9).contains(&u)).then_some(t)
    }
}

fn orient(a: Vec2, b: Vec2, c: Vec2) -> f64 {
    (b - a).perp(&(c - a))
}

fn on_segment(s: &Segment, p: Vec2) -> bool {
    p.x >= s.a.x.min(s.b.x) - 1e-12
        && p.x <= s.a.x.max(s.b.x) + 1e-12
        && p.y >= s.a.y.min(s.b.y) - 1e-12
        && p.y <= s.a.y.max(s.b.y) + 1e-12
}

/// Distance along the ray `origin + t·dir` (`dir` a unit vector) to a circle.
pub fn ray_circle(origin: Vec2, dir: Vec2, centre: Vec2, radius: f64) -> Option<f64> {
    let m = origin - centre;
    let b = m.dot(&dir);
    let c = m.dot(&m) - radius * radius;
    if c > 0.0 && b > 0.0 {
        return None;
    }
    let disc = b * b - c;
    if disc < 0.0 {
        return None;
    }
    Some((-b - disc.sqrt()).max(0.0))
}

/// Whether `p` lies inside the polygon (even-odd rule).
pub fn point_in_polygon(p: Vec2, polygon: &[Vec2]) -> bool {
    let mut inside = false;
    let n = polygon.len();
    for i in 0..n {
        let (a, b) = (polygon[i], polygon[(i + 1) % n]);
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
            if p.x < x {
                inside = !inside;
            }
        }
    }
    inside
}

/// The edges of a closed polygon.
pub fn polygon_edges(polygon: &[Vec2]) -> impl Iterator<Item = Segment> + '_ {
    let n = polygon.len();
    (0..n).map(move |i| Segment::new(polygon[i], polygon[(i + 1) % n]))
}

/// The shortest distance from a closed polygon (its edges and inside) to a
/// segment: 0 when the segment touches it or lies inside.
pub fn polygon_distance(polygon: &[Vec2], s: &Segment) -> f64 {
    if point_in_polygon(s.a, polygon) {
        return 0.0;
    }
    polygon_edges(polygon)
        .map(|e| e.distance_to(s))
        .fold(f64::INFINITY, f64::min)
}

/// An axis-aligned box: for a cheap test before an exact one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// The smallest x and y.
    pub lo: Vec2,
    /// The largest x and y.
    pub hi: Vec2,
}

impl Bounds {
    /// The box round a segment.
    pub fn of_segment(s: &Segment) -> Self {
        Self {
            lo: Vec2::new(s.a.x.min(s.b.x), s.a.y.min(s.b.y)),
            hi: Vec2::new(s.a.x.max(s.b.x), s.a.y.max(s.b.y)),
        }
    }

    /// The box round some points (an empty box for none).
    pub fn of_points(points: &[Vec2]) -> Self {
        Self {
            lo: points
                .iter()
                .fold(Vec2::repeat(f64::INFINITY), |m, p| m.inf(p)),
            hi: points
                .iter()
                .fold(Vec2::repeat(f64::NEG_INFINITY), |m, p| m.sup(p)),
        }
    }

    /// Whether the boxes overlap or lie within `slack` of each other.
    pub fn meets(&self, o: &Bounds, slack: f64) -> bool {
        self.lo.x <= o.hi.x + slack
            && o.lo.x <= self.hi.x + slack
            && self.lo.y <= o.hi.y + slack
            && o.lo.y <= self.hi.y + slack
    }
}

/// How far beyond a rectangle's bounding box [`Rect::touches_any`] still
/// asks a segment, m: far more than rounding can move a point across a side.
pub const BOX_SLACK_M: f64 = 1e-6;

/// An oriented rectangle: a pose and half extents along its own x and y.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    /// Centre and orientation.
    pub pose: Pose2,
    /// Half the extent along the rectangle's x axis.
    pub half_x: f64,
    /// Half the extent along the rectangle's y axis.
    pub half_y: f64,
}

impl Rect {
    /// Whether a world-frame point lies inside (or on the border).
    pub fn contains(&self, p: Vec2) -> bool {
        self.contains_in(&self.pose.frame(), p)
    }

    /// [`Rect::contains`] with the rectangle's frame already at hand.
    fn contains_in(&self, frame: &Frame, p: Vec2) -> bool {
        let l = frame.to_local(p);
        l.x.abs() <= self.half_x && l.y.abs() <= self.half_y
    }

    /// The four corners, counter-clockwise, world frame.
    pub fn corners(&self) -> [Vec2; 4] {
        let frame_of = self.pose.frame();
        let (hx, hy) = (self.half_x, self.half_y);
        [
            Vec2::new(hx, hy),
            Vec2::new(-hx, hy),
            Vec2::new(-hx, -hy),
            Vec2::new(hx, -hy),
        ]
        .map(|c| frame_of.to_world(c))
    }

    /// Whether a segment touches the rectangle.
    pub fn touches_segment(&self, s: &Segment) -> bool {
        self.touches_segment_in(&self.pose.frame(), &self.corners(), s)
    }

    /// [`Rect::touches_segment`] with the frame and the corners at hand.
    fn touches_segment_in(&self, frame: &Frame, c: &[Vec2; 4], s: &Segment) -> bool {
        if self.contains_in(frame, s.a) || self.contains_in(frame, s.b) {
            return true;
        }
        (0..4).any(|i| Segment::new(c[i], c[(i + 1) % 4]).intersects(s))
    }

    /// Whether any of `segments` touches the rectangle, as
    /// [`Rect::touches_segment`] says; it is asked only of the segments
    /// whose bounding box comes within [`BOX_SLACK_M`] of the rectangle's
    /// (no other can touch it).
    pub fn touches_any(&self, segments: &[Segment]) -> bool {
        let frame = self.pose.frame();
        let c = self.corners();
        let reach = Bounds::of_points(&c);
        segments
            .iter()
            .filter(|s| Bounds::of_segment(s).meets(&reach, BOX_SLACK_M))
            .any(|s| self.touches_segment_in(&frame, &c, s))
    }

    /// Distance from a world-frame point to the rectangle (0 inside).
    pub fn distance(&self, p: Vec2) -> f64 {
        let l = self.pose.to_local(p);
        let dx = (l.x.abs() - self.half_x).max(0.0);
        let dy = (l.y.abs() - self.half_y).max(0.0);
        dx.hypot(dy)
    }

    /// Whether a circle touches the rectangle.
    pub fn touches_circle(&self, centre: Vec2, radius: f64) -> bool {
        self.distance(centre) <= radius
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI, TAU};

    #[test]
    fn touching_any_of_many_segments_is_asking_each() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let mut touching = 0;
        for _ in 0..3000 {
            let rect = Rect {
                pose: Pose2::new(
                    rng.gen_range(-1.0..1.0),
                    rng.gen_range(-1.0..1.0),
                    rng.gen_range(-PI..PI),
                ),
                half_x: rng.gen_range(0.05..0.5),
                half_y: rng.gen_range(0.05..0.5),
            };
            let mut p = || Vec2::new(rng.gen_range(-2.0..2.0), rng.gen_range(-2.0..2.0));
            let mut segments: Vec<Segment> = (0..8).map(|_| Segment::new(p(), p())).collect();
            // A segment along a side and one ending on a corner: on the border.
            let c = rect.corners();
            segments.push(Segment::new(c[0], c[1]));
            segments.push(Segment::new(c[2], c[2] + Vec2::new(1.0, 1.0)));
            for k in 0..segments.len() {
                let some = &segments[k..k + 1];
                let want = some.iter().any(|s| rect.touches_segment(s));
                assert_eq!(rect.touches_any(some), want, "{rect:?} {some:?}");
                touching += usize::from(want);
            }
            assert_eq!(
                rect.touches_any(&segments[..8]),
                segments[..8].iter().any(|s| rect.touches_segment(s))
            );
        }
        // Both answers were asked often.
        assert!(touching > 6000 && touching < 27000, "{touching}");
    }

    #[test]
    fn ray_hits_a_wall_at_the_analytic_distance() {
        // A wall x = 2, the ray from the origin at 30°: distance 2 / cos 30°.
        let wall = Segment::new(Vec2::new(2.0, -5.0), Vec2::new(2.0, 5.0));
        let a = 30f64.to_radians();
        let t = wall
            .ray_hit(Vec2::default(), Vec2::new(a.cos(), a.sin()))
            .unwrap();
        assert!((t - 2.0 / a.cos()).abs() < 1e-12);
        // Pointing away: no hit.
        assert!(
            wall.ray_hit(Vec2::default(), Vec2::new(-1.0, 0.0))
                .is_none()
        );
    }

    fn close(a: Pose2, b: Pose2) -> bool {
        a.p.metric_distance(&b.p) < 1e-12 && wrap_angle(a.yaw - b.yaw).abs() < 1e-12
    }

    #[test]
    fn poses_compose_invert_and_give_the_step_between_them() {
        // One metre ahead of a robot at (1, 2) facing +y is (1, 3).
        let robot = Pose2::new(1.0, 2.0, FRAC_PI_2);
        let ahead = robot * Pose2::new(1.0, 0.0, FRAC_PI_2);
        assert!(close(ahead, Pose2::new(1.0, 3.0, PI)));
        assert!(close(robot * robot.inverse(), Pose2::default()));
        // The odometry step from one pose to the next, applied to the first,
        // gives the second, whatever the frame: headings wrap across ±π.
        let (a, b) = (Pose2::new(0.3, -1.0, 3.1), Pose2::new(0.5, -0.8, -3.1));
        let step = a.delta_to(&b);
        assert!(close(a * step, b));
        assert!((step.yaw - (TAU - 6.2)).abs() < 1e-12);
        // Points go to and from the frame.
        let q = Vec2::new(-0.4, 2.5);
        assert!(robot.to_local(robot.to_world(q)).metric_distance(&q) < 1e-12);
        assert!(
            robot
                .to_world(Vec2::new(0.0, 1.0))
                .metric_distance(&Vec2::new(0.0, 2.0))
                < 1e-12
        );
    }

    #[test]
    fn ray_meets_a_circle_at_its_near_side() {
        let t = ray_circle(
            Vec2::default(),
            Vec2::new(1.0, 0.0),
            Vec2::new(3.0, 0.0),
            0.5,
        )
        .unwrap();
        assert!((t - 2.5).abs() < 1e-12);
        assert!(
            ray_circle(
                Vec2::default(),
                Vec2::new(0.0, 1.0),
                Vec2::new(3.0, 0.0),
                0.5
            )
            .is_none()
        );
    }

    #[test]
    fn rectangle_contact() {
        let r = Rect {
            pose: Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2),
            half_x: 0.175,
            half_y: 0.205,
        };
        // Rotated 90°: the robot's width (y, 0.41 m) lies along world x.
        assert!(r.contains(Vec2::new(0.2, 0.0)));
        assert!(!r.contains(Vec2::new(0.0, 0.2)));
        let wall = Segment::new(Vec2::new(0.21, -1.0), Vec2::new(0.21, 1.0));
        assert!(!r.touches_segment(&wall));
        let wall = Segment::new(Vec2::new(0.2, -1.0), Vec2::new(0.2, 1.0));
        assert!(r.touches_segment(&wall));
        assert!(r.touches_circle(Vec2::new(0.0, 0.4), 0.23));
        assert!(!r.touches_circle(Vec2::new(0.0, 0.4), 0.2));
    }

    #[test]
    fn wrap_angle_range() {
        for a in [-10.0, -3.2, 0.0, 3.2, 7.0, std::f64::consts::PI] {
            let w = wrap_angle(a);
            assert!(w > -std::f64::consts::PI - 1e-12 && w <= std::f64::consts::PI + 1e-12);
            assert!(
                ((w - a) / std::f64::consts::TAU).fract().abs() < 1e-9
                    || ((w - a) / std::f64::consts::TAU).fract().abs() > 1.0 - 1e-9
            );
        }
    }

    #[test]
    fn polygon_membership() {
        let sq = [
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.0),
        ];
        assert!(point_in_polygon(Vec2::new(0.5, 0.5), &sq));
        assert!(!point_in_polygon(Vec2::new(1.5, 0.5), &sq));
    }
}
