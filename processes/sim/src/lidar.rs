//! The laser range finder: 1000 beams over −2..+2 rad, cast against every solid
//! segment and person in the world.
//!
//! Each segment is visited once per scan: its two end points give the angular
//! interval it covers, and only the beams inside that interval are tested, so a
//! scan costs one ray test per beam per segment that beam can actually see.
//! The segments are visited nearest first, and a beam that already ends
//! nearer than a segment's nearest point skips its ray test, so a wall
//! hidden behind another costs a comparison per beam, not a division.

use pico_world::Pose2;
use pico_world::geometry::{Segment, Vec2, ray_circle, wrap_angle};

/// Number of beams.
pub const BEAMS: usize = pico_ipc_types::SCAN_BEAMS;
/// Angle of beam 0 in the robot frame.
pub const ANGLE_MIN: f64 = -2.0;
/// Angle between beams.
pub const ANGLE_INC: f64 = 4.0 / (BEAMS as f64 - 1.0);

/// Precomputed beam directions, and the scan's segments in the sensor frame.
#[derive(Debug, Clone)]
pub struct Lidar {
    dirs: Vec<Vec2>,
    /// Each segment in the sensor frame, with its distance from the sensor.
    near_first: Vec<(f64, Segment)>,
}

/// How much nearer than a segment's distance from the sensor rounding can
/// put a beam's hit on it, m (far more than it does).
const HIT_SLACK_M: f64 = 1e-6;

/// How far past its ends, as a share of its length, the ray test
/// (`Segment::ray_hit`) lets a beam hit a segment: a hit can be nearer than
/// the segment by this much of its length, whatever the map's size.
const HIT_SLACK_PER_LENGTH: f64 = 1e-9;

impl Default for Lidar {
    fn default() -> Self {
        Self::new()
    }
}

impl Lidar {
    /// PICO's laser range finder.
    pub fn new() -> Self {
        let dirs = (0..BEAMS)
            .map(|i| {
                let a = ANGLE_MIN + i as f64 * ANGLE_INC;
                Vec2::new(a.cos(), a.sin())
            })
            .collect();
        Self {
            dirs,
            near_first: Vec::new(),
        }
    }

    /// The exact distance along each beam to the nearest solid from a sensor at
    /// `pose`; `f64::INFINITY` where nothing is hit.
    pub fn cast(
        &mut self,
        pose: Pose2,
        segments: &[Segment],
        circles: &[(Vec2, f64)],
        out: &mut [f64; BEAMS],
    ) {
        out.fill(f64::INFINITY);
        let frame = pose.frame();
        for &(centre, radius) in circles {
            let c = frame.to_local(centre);
            let dist = c.norm();
            if dist <= radius {
                out.fill(0.0);
                return;
            }
            let mid = c.y.atan2(c.x);
            let half = (radius / dist).asin() + ANGLE_INC;
            let (lo, hi) = (wrap_angle(mid - half), wrap_angle(mid + half));
            let hit = |d: Vec2| ray_circle(Vec2::default(), d, c, radius);
            if lo <= hi {
                self.cast_interval(lo, hi, f64::NEG_INFINITY, hit, out);
            } else {
                self.cast_interval(lo, std::f64::consts::PI, f64::NEG_INFINITY, hit, out);
                self.cast_interval(-std::f64::consts::PI, hi, f64::NEG_INFINITY, hit, out);
            }
        }
        // A beam's range is the least of its hits, whatever the order they
        // are found in; nearest first lets the hidden ones be skipped.
        let mut near_first = std::mem::take(&mut self.near_first);
        near_first.clear();
        near_first.extend(segments.iter().map(|s| {
            let local = Segment::new(frame.to_local(s.a), frame.to_local(s.b));
            (local.distance(Vec2::default()), local)
        }));
        near_first.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        for &(dist, local) in &near_first {
            let (a, b) = (local.a, local.b);
            let (ta, tb) = (a.y.atan2(a.x), b.y.atan2(b.x));
            let (lo, hi) = if ta <= tb { (ta, tb) } else { (tb, ta) };
            let nearest = dist - HIT_SLACK_M - HIT_SLACK_PER_LENGTH * (b - a).norm();
            let hit = |d: Vec2| local.ray_hit(Vec2::default(), d);
            if hi - lo <= std::f64::consts::PI {
                self.cast_interval(lo, hi, nearest, hit, out);
            } else {
                // The segment passes behind the sensor: it covers [hi, π] ∪ [−π, lo].
                self.cast_interval(hi, std::f64::consts::PI, nearest, hit, out);
                self.cast_interval(-std::f64::consts::PI, lo, nearest, hit, out);
            }
        }
        self.near_first = near_first;
    }

    /// Tests the beams between the angles `lo` and `hi` against a solid no
    /// nearer than `nearest`, keeping each beam's least range.
    fn cast_interval(
        &self,
        lo: f64,
        hi: f64,
        nearest: f64,
        hit: impl Fn(Vec2) -> Option<f64>,
        out: &mut [f64; BEAMS],
    ) {
        if hi < ANGLE_MIN || lo > -ANGLE_MIN {
            return;
        }
        // One beam of slack on each side: the end points' own beams may hit.
        let first = (((lo - ANGLE_MIN) / ANGLE_INC).floor() as i64 - 1).max(0) as usize;
        let last = (((hi - ANGLE_MIN) / ANGLE_INC).ceil() as i64 + 1).min(BEAMS as i64 - 1);
        if last < 0 {
            return;
        }
        let range = first..=last as usize;
        for (dir, r) in self.dirs[range.clone()].iter().zip(&mut out[range]) {
            if *r <= nearest {
                continue;
            }
            if let Some(t) = hit(*dir)
                && t < *r
            {
                *r = t;
            }
        }
    }

    /// The angle of beam `i` in the robot frame.
    pub fn angle(i: usize) -> f64 {
        ANGLE_MIN + i as f64 * ANGLE_INC
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn beam_at(angle: f64) -> usize {
        ((angle - ANGLE_MIN) / ANGLE_INC).round() as usize
    }

    fn wall(ax: f64, ay: f64, bx: f64, by: f64) -> Segment {
        Segment::new(Vec2::new(ax, ay), Vec2::new(bx, by))
    }

    #[test]
    fn a_wall_ahead_reads_its_distance_over_the_cosine() {
        let mut lidar = Lidar::new();
        let mut out = [0.0; BEAMS];
        lidar.cast(
            Pose2::new(0.0, 0.0, 0.0),
            &[wall(2.0, -10.0, 2.0, 10.0)],
            &[],
            &mut out,
        );
        for i in [0, 250, 499, 500, 750, 999] {
            let a = Lidar::angle(i);
            if a.cos() > 0.0 {
                assert!((out[i] - 2.0 / a.cos()).abs() < 1e-9, "beam {i}");
            } else {
                assert!(out[i].is_infinite(), "beam {i} looks away from the wall");
            }
        }
    }

    #[test]
    fn pose_rotation_and_translation_are_applied() {
        // Robot at (1, 1) facing +y; a wall y = 4 is 3 m straight ahead.
        let mut lidar = Lidar::new();
        let mut out = [0.0; BEAMS];
        let pose = Pose2::new(1.0, 1.0, std::f64::consts::FRAC_PI_2);
        lidar.cast(pose, &[wall(-5.0, 4.0, 5.0, 4.0)], &[], &mut out);
        let i = beam_at(0.0);
        assert!((out[i] - 3.0 / Lidar::angle(i).cos()).abs() < 1e-9);
    }

    #[test]
    fn beams_pass_an_open_doorway_and_stop_at_a_closed_door() {
        // A wall x = 2 with a doorway from y = -0.5 to 0.5, and a far wall x = 6.
        let walls = [
            wall(2.0, -5.0, 2.0, -0.5),
            wall(2.0, 0.5, 2.0, 5.0),
            wall(6.0, -5.0, 6.0, 5.0),
        ];
        let mut lidar = Lidar::new();
        let mut open = [0.0; BEAMS];
        lidar.cast(Pose2::default(), &walls, &[], &mut open);
        let ahead = beam_at(0.0);
        assert!(
            (open[ahead] - 6.0 / Lidar::angle(ahead).cos()).abs() < 1e-9,
            "through the doorway"
        );
        let mut closed = [0.0; BEAMS];
        let door = wall(2.0, -0.5, 2.0, 0.5);
        let mut with_door = walls.to_vec();
        with_door.push(door);
        lidar.cast(Pose2::default(), &with_door, &[], &mut closed);
        assert!(
            (closed[ahead] - 2.0 / Lidar::angle(ahead).cos()).abs() < 1e-9,
            "stopped by the door"
        );
    }

    #[test]
    fn a_person_shadows_the_wall_behind() {
        let mut lidar = Lidar::new();
        let mut out = [0.0; BEAMS];
        lidar.cast(
            Pose2::default(),
            &[wall(5.0, -5.0, 5.0, 5.0)],
            &[(Vec2::new(2.0, 0.0), 0.2)],
            &mut out,
        );
        let ahead = beam_at(0.0);
        // The beam nearest 0 rad meets the circle's near side at about 1.8 m.
        assert!((out[ahead] - 1.8).abs() < 1e-3, "{}", out[ahead]);
        // Well off to the side, the wall is seen again.
        let side = beam_at(0.5);
        assert!((out[side] - 5.0 / 0.5f64.cos()).abs() < 1e-2);
    }

    #[test]
    fn a_wall_behind_the_sensor_is_seen_only_inside_the_field_of_view() {
        // Wall x = -1 (behind): beams at ±2 rad (114.6°) see it, 0 rad does not.
        let mut lidar = Lidar::new();
        let mut out = [0.0; BEAMS];
        lidar.cast(
            Pose2::default(),
            &[wall(-1.0, -10.0, -1.0, 10.0)],
            &[],
            &mut out,
        );
        assert!(out[beam_at(0.0)].is_infinite());
        assert!((out[0] - 1.0 / (-Lidar::angle(0).cos())).abs() < 1e-9);
        assert!((out[BEAMS - 1] - 1.0 / (-Lidar::angle(BEAMS - 1).cos())).abs() < 1e-9);
    }

    /// Every beam against every segment and circle, in the order given.
    fn every_beam_against_everything(
        pose: Pose2,
        segments: &[Segment],
        circles: &[(Vec2, f64)],
    ) -> Vec<f64> {
        let frame = pose.frame();
        (0..BEAMS)
            .map(|i| {
                let a = Lidar::angle(i);
                let d = Vec2::new(a.cos(), a.sin());
                let mut r = f64::INFINITY;
                for s in segments {
                    let local = Segment::new(frame.to_local(s.a), frame.to_local(s.b));
                    if let Some(t) = local.ray_hit(Vec2::default(), d) {
                        r = r.min(t);
                    }
                }
                for &(c, radius) in circles {
                    let c = frame.to_local(c);
                    if c.norm() <= radius {
                        return 0.0;
                    }
                    if let Some(t) = ray_circle(Vec2::default(), d, c, radius) {
                        r = r.min(t);
                    }
                }
                r
            })
            .collect()
    }

    proptest::proptest! {
        /// Skipping the hidden segments changes no range, not even in its
        /// last bit: the cast is what testing every beam against every solid
        /// gives.
        #[test]
        fn the_cast_is_every_beam_against_every_solid_bit_for_bit(
            walls in proptest::collection::vec((-6.0..6.0f64, -6.0..6.0f64, -6.0..6.0f64, -6.0..6.0f64), 0..40),
            people in proptest::collection::vec((-6.0..6.0f64, -6.0..6.0f64, 0.1..0.4f64), 0..4),
            (x, y, yaw) in (-3.0..3.0f64, -3.0..3.0f64, -3.2..3.2f64),
        ) {
            let segments: Vec<Segment> =
                walls.iter().map(|&(ax, ay, bx, by)| wall(ax, ay, bx, by)).collect();
            let circles: Vec<(Vec2, f64)> =
                people.iter().map(|&(cx, cy, r)| (Vec2::new(cx, cy), r)).collect();
            let pose = Pose2::new(x, y, yaw);
            let mut lidar = Lidar::new();
            let mut out = [0.0; BEAMS];
            lidar.cast(pose, &segments, &circles, &mut out);
            let oracle = every_beam_against_everything(pose, &segments, &circles);
            for (i, (got, want)) in out.iter().zip(&oracle).enumerate() {
                proptest::prop_assert_eq!(got.to_bits(), want.to_bits(), "beam {}", i);
            }
        }
    }
}
