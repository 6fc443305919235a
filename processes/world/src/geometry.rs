//! Plane geometry in metres: points, segments, rays, circles, polygons.

use std::ops::{Add, Mul, Sub};

/// A point or vector in the plane.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Vec2 {
    /// x in metres.
    pub x: f64,
    /// y in metres.
    pub y: f64,
}

impl Vec2 {
    /// The point (x, y).
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }
    /// Dot product.
    pub fn dot(self, o: Self) -> f64 {
        self.x * o.x + self.y * o.y
    }
    /// z component of the cross product.
    pub fn cross(self, o: Self) -> f64 {
        self.x * o.y - self.y * o.x
    }
    /// Length.
    pub fn norm(self) -> f64 {
        self.x.hypot(self.y)
    }
    /// Rotated counter-clockwise by `a` radians.
    pub fn rotated(self, a: f64) -> Self {
        let (s, c) = a.sin_cos();
        Self::new(c * self.x - s * self.y, s * self.x + c * self.y)
    }
    /// Distance to `o`.
    pub fn dist(self, o: Self) -> f64 {
        (self - o).norm()
    }
    /// Whether both coordinates are finite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
}

impl Add for Vec2 {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self::new(self.x + o.x, self.y + o.y)
    }
}
impl Sub for Vec2 {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Self::new(self.x - o.x, self.y - o.y)
    }
}
impl Mul<f64> for Vec2 {
    type Output = Self;
    fn mul(self, k: f64) -> Self {
        Self::new(self.x * k, self.y * k)
    }
}

/// A pose in the plane: position and heading.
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
    /// A point given in this pose's frame, expressed in the parent frame.
    pub fn to_world(&self, local: Vec2) -> Vec2 {
        self.p + local.rotated(self.yaw)
    }
    /// A parent-frame point expressed in this pose's frame.
    pub fn to_local(&self, world: Vec2) -> Vec2 {
        (world - self.p).rotated(-self.yaw)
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
        self.a.dist(self.b)
    }
    /// The closest point of the segment to `p`.
    pub fn closest(&self, p: Vec2) -> Vec2 {
        let d = self.b - self.a;
        let len2 = d.dot(d);
        if len2 <= f64::EPSILON {
            return self.a;
        }
        let t = ((p - self.a).dot(d) / len2).clamp(0.0, 1.0);
        self.a + d * t
    }
    /// Distance from `p` to the segment.
    pub fn distance(&self, p: Vec2) -> f64 {
        self.closest(p).dist(p)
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
    /// Distance along the ray `origin + t·dir` (`dir` a unit vector) to this
    /// segment, if the ray hits it at t ≥ 0.
    pub fn ray_hit(&self, origin: Vec2, dir: Vec2) -> Option<f64> {
        let e = self.b - self.a;
        let denom = dir.cross(e);
        if denom.abs() < 1e-12 {
            return None;
        }
        let w = self.a - origin;
        let t = w.cross(e) / denom;
        let u = w.cross(dir) / denom;
        (t >= 0.0 && (-1e-9..=1.0 + 1e-9).contains(&u)).then_some(t)
    }
}

fn orient(a: Vec2, b: Vec2, c: Vec2) -> f64 {
    (b - a).cross(c - a)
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
    let b = m.dot(dir);
    let c = m.dot(m) - radius * radius;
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
        let l = self.pose.to_local(p);
        l.x.abs() <= self.half_x && l.y.abs() <= self.half_y
    }

    /// The four corners, counter-clockwise, world frame.
    pub fn corners(&self) -> [Vec2; 4] {
        let (hx, hy) = (self.half_x, self.half_y);
        [
            Vec2::new(hx, hy),
            Vec2::new(-hx, hy),
            Vec2::new(-hx, -hy),
            Vec2::new(hx, -hy),
        ]
        .map(|c| self.pose.to_world(c))
    }

    /// Whether a segment touches the rectangle.
    pub fn touches_segment(&self, s: &Segment) -> bool {
        if self.contains(s.a) || self.contains(s.b) {
            return true;
        }
        let c = self.corners();
        (0..4).any(|i| Segment::new(c[i], c[(i + 1) % 4]).intersects(s))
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
