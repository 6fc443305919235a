//! Between ROS messages and the set's samples: plain functions, both ways
//! (the bridge reads the robot's messages; the ROS-side robot writes them).

use crate::msgs::{geometry_msgs, nav_msgs, sensor_msgs, std_msgs};
use crate::profile::{Caps, Mount};
use pico_ipc_types::{BaseCommand, Odometry, RawScan, SCAN_BEAMS};
use roslibrust::codegen::integral_types::Time;

/// A ROS time in nanoseconds since the epoch; `None` for the zero stamp a
/// message gets when its sender left it unset (`rostopic pub` does).
pub fn stamp_ns(t: &Time) -> Option<u64> {
    let ns = i128::from(t.secs) * 1_000_000_000 + i128::from(t.nsecs);
    u64::try_from(ns).ok().filter(|&n| n > 0)
}

/// A ROS time from nanoseconds since the epoch.
pub fn time_of_ns(ns: u64) -> Time {
    Time {
        secs: i32::try_from(ns / 1_000_000_000).unwrap_or(i32::MAX),
        nsecs: (ns % 1_000_000_000) as i32,
    }
}

/// How a scan was fitted into the contract's [`RawScan`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ScanFit {
    /// Beams the laser sent.
    pub beams_in: usize,
    /// Beams the sample carries.
    pub beams_out: usize,
    /// Every `step` beams of the laser make one of the sample (1: all kept).
    pub step: usize,
}

/// Fills `out`'s geometry and ranges from `scan`, taken by a laser mounted
/// at `mount` on the base (the sample's angles and ranges are then from the
/// base's centre, its zero ahead of the base). A scan of more beams than
/// [`SCAN_BEAMS`] is decimated: each group of `step` beams becomes the
/// nearest valid return among them, so nothing close is dropped. Ranges
/// outside the laser's own limits, and non-finite ones, become "no return"
/// (infinity). The header is left to the caller.
pub fn scan_into(scan: &sensor_msgs::LaserScan, mount: &Mount, out: &mut RawScan) -> ScanFit {
    let n = scan.ranges.len();
    let step = n.div_ceil(SCAN_BEAMS).max(1);
    let count = n.div_ceil(step);
    let valid = |r: f32| {
        r.is_finite()
            && r >= scan.range_min
            && (r <= scan.range_max || !scan.range_max.is_finite() || scan.range_max <= 0.0)
    };
    out.count = count as u32;
    out.angle_min_rad = scan.angle_min + mount.yaw_rad as f32;
    out.angle_increment_rad = scan.angle_increment * step as f32;
    out.range_min_m = scan.range_min;
    out.range_max_m = scan.range_max;
    out.ranges_m.fill(f32::INFINITY);
    if mount.x_m == 0.0 && mount.y_m == 0.0 {
        for (k, group) in scan.ranges.chunks(step).enumerate() {
            out.ranges_m[k] = group
                .iter()
                .copied()
                .filter(|&r| valid(r))
                .fold(f32::INFINITY, f32::min);
        }
    } else {
        // The laser sits off the centre: every return is moved to the
        // base's centre and put in the beam of its new direction.
        for (i, &r) in scan.ranges.iter().enumerate() {
            if !valid(r) {
                continue;
            }
            let a = f64::from(scan.angle_min)
                + mount.yaw_rad
                + i as f64 * f64::from(scan.angle_increment);
            let (x, y) = (
                mount.x_m + f64::from(r) * a.cos(),
                mount.y_m + f64::from(r) * a.sin(),
            );
            let inc = f64::from(out.angle_increment_rad);
            if inc == 0.0 {
                continue;
            }
            let k = ((y.atan2(x) - f64::from(out.angle_min_rad)) / inc).round();
            if k >= 0.0 && (k as usize) < count {
                let slot = &mut out.ranges_m[k as usize];
                *slot = slot.min(x.hypot(y) as f32);
            }
        }
    }
    ScanFit {
        beams_in: n,
        beams_out: count,
        step,
    }
}

/// The yaw of a quaternion (rotation about z), rad, normalised first (a
/// scaled quaternion is the same rotation); `None` for no rotation (zero or
/// not finite).
pub fn yaw_of(q: &geometry_msgs::Quaternion) -> Option<f64> {
    let n = (q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z).sqrt();
    if !n.is_finite() || n < 1e-6 {
        return None;
    }
    let (w, x, y, z) = (q.w / n, q.x / n, q.y / n, q.z / n);
    Some((2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z)))
}

/// The set's odometry from the robot's (pose in its odometry frame); `None`
/// when the position is not finite or the orientation is no rotation.
pub fn odometry_of(msg: &nav_msgs::Odometry) -> Option<Odometry> {
    let p = &msg.pose.pose;
    if !(p.position.x.is_finite() && p.position.y.is_finite()) {
        return None;
    }
    Some(Odometry {
        x_m: p.position.x,
        y_m: p.position.y,
        yaw_rad: yaw_of(&p.orientation)?,
        ..Default::default()
    })
}

/// The robot's Twist for a command of drive, each component clamped to
/// `caps`; a non-finite component is sent as zero.
pub fn twist_of(cmd: &BaseCommand, caps: &Caps) -> geometry_msgs::Twist {
    let clamp = |v: f64, cap: f64| {
        if v.is_finite() {
            v.clamp(-cap, cap)
        } else {
            0.0
        }
    };
    geometry_msgs::Twist {
        linear: geometry_msgs::Vector3 {
            x: clamp(cmd.vx_mps, caps.vx_mps),
            y: clamp(cmd.vy_mps, caps.vy_mps),
            z: 0.0,
        },
        angular: geometry_msgs::Vector3 {
            x: 0.0,
            y: 0.0,
            z: clamp(cmd.wz_radps, caps.wz_radps),
        },
    }
}

/// Zero velocity.
pub fn zero_twist() -> geometry_msgs::Twist {
    geometry_msgs::Twist::default()
}

/// A Twist as the set's command (the ROS-side robot's way in).
pub fn command_of(t: &geometry_msgs::Twist) -> BaseCommand {
    BaseCommand {
        vx_mps: t.linear.x,
        vy_mps: t.linear.y,
        wz_radps: t.angular.z,
        ..Default::default()
    }
}

fn header(stamp_ns: u64, seq: u32, frame: &str) -> std_msgs::Header {
    std_msgs::Header {
        seq,
        stamp: time_of_ns(stamp_ns),
        frame_id: frame.to_owned(),
    }
}

/// The set's raw scan as a LaserScan stamped `stamp_ns` (what the
/// ROS-side robot publishes, as the course simulator does).
pub fn laser_of(scan: &RawScan, stamp_ns: u64, seq: u32, rate_hz: f32) -> sensor_msgs::LaserScan {
    let ranges = scan.ranges().to_vec();
    let last = ranges.len().saturating_sub(1) as f32;
    sensor_msgs::LaserScan {
        header: header(stamp_ns, seq, "laser"),
        angle_min: scan.angle_min_rad,
        angle_max: scan.angle_min_rad + last * scan.angle_increment_rad,
        angle_increment: scan.angle_increment_rad,
        time_increment: 0.0,
        scan_time: 1.0 / rate_hz,
        range_min: scan.range_min_m,
        range_max: scan.range_max_m,
        ranges,
        intensities: Vec::new(),
    }
}

/// The set's odometry as a nav_msgs/Odometry stamped `stamp_ns`.
pub fn ros_odometry_of(odom: &Odometry, stamp_ns: u64, seq: u32) -> nav_msgs::Odometry {
    let (s, c) = (odom.yaw_rad / 2.0).sin_cos();
    let mut msg = nav_msgs::Odometry {
        header: header(stamp_ns, seq, "odom"),
        child_frame_id: "base_link".to_owned(),
        ..Default::default()
    };
    msg.pose.pose.position.x = odom.x_m;
    msg.pose.pose.position.y = odom.y_m;
    msg.pose.pose.orientation = geometry_msgs::Quaternion {
        x: 0.0,
        y: 0.0,
        z: s,
        w: c,
    };
    msg
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    fn scan(n: usize, half_fov: f32, r: impl Fn(usize) -> f32) -> sensor_msgs::LaserScan {
        sensor_msgs::LaserScan {
            angle_min: -half_fov,
            angle_max: half_fov,
            angle_increment: 2.0 * half_fov / (n - 1) as f32,
            range_min: 0.01,
            range_max: 10.0,
            ranges: (0..n).map(r).collect(),
            ..Default::default()
        }
    }

    #[test]
    fn a_scan_of_the_contracts_geometry_passes_as_it_is() {
        let s = scan(1000, 2.0, |i| 1.0 + i as f32 * 0.001);
        let mut out = RawScan::new(Default::default());
        let fit = scan_into(&s, &Mount::default(), &mut out);
        assert_eq!((fit.step, fit.beams_out), (1, 1000));
        assert_eq!(out.ranges(), &s.ranges[..]);
        assert_eq!(out.angle_min_rad, -2.0);
        assert!((out.angle(999) - 2.0).abs() < 1e-5);
    }

    #[test]
    fn a_wider_laser_with_more_beams_is_decimated_keeping_the_nearest() {
        // The Hokuyo of the real PICO: 1081 beams over ±2.35 rad.
        let s = scan(1081, 2.35, |i| if i == 501 { 0.3 } else { 4.0 });
        let mut out = RawScan::new(Default::default());
        let fit = scan_into(&s, &Mount::default(), &mut out);
        assert_eq!((fit.beams_in, fit.step, fit.beams_out), (1081, 2, 541));
        assert_eq!(out.count, 541);
        assert!((out.angle_min_rad + 2.35).abs() < 1e-6);
        assert!((out.angle(540) - 2.35).abs() < 1e-4, "{}", out.angle(540));
        // Beam 501 falls in group 250 (beams 500 and 501): its 0.3 m is kept.
        assert_eq!(out.ranges()[250], 0.3);
        assert_eq!(out.ranges()[251], 4.0);
    }

    #[test]
    fn returns_outside_the_lasers_limits_are_no_returns() {
        let s = scan(10, 1.0, |i| match i {
            0 => 0.001,
            1 => 11.0,
            2 => f32::NAN,
            _ => 2.0,
        });
        let mut out = RawScan::new(Default::default());
        scan_into(&s, &Mount::default(), &mut out);
        assert!(out.ranges()[..3].iter().all(|r| r.is_infinite()));
        assert_eq!(out.ranges()[3], 2.0);
    }

    #[test]
    fn a_laser_ahead_of_the_centre_sees_a_wall_further_from_the_centre() {
        // A wall 2 m ahead of the laser, the laser 0.1 m ahead of the centre:
        // straight ahead the centre is 2.1 m from it; the zero turned by the
        // mounting yaw.
        let s = scan(401, 1.0, |_| 0.0).clone();
        let s = sensor_msgs::LaserScan {
            ranges: (0..401)
                .map(|i| {
                    let a = -1.0 + i as f32 * s.angle_increment;
                    2.0 / a.cos()
                })
                .collect(),
            ..s
        };
        let mut out = RawScan::new(Default::default());
        let mount = Mount {
            x_m: 0.1,
            y_m: 0.0,
            yaw_rad: 0.0,
        };
        scan_into(&s, &mount, &mut out);
        assert!(
            (out.ranges()[200] - 2.1).abs() < 1e-4,
            "{}",
            out.ranges()[200]
        );
        let turned = Mount {
            yaw_rad: 0.5,
            ..Mount::default()
        };
        scan_into(&s, &turned, &mut out);
        assert!((out.angle_min_rad + 0.5).abs() < 1e-6);
    }

    #[test]
    fn commands_are_capped_and_never_non_finite() {
        let caps = Caps {
            vx_mps: 0.5,
            vy_mps: 0.5,
            wz_radps: 1.2,
        };
        let cmd = BaseCommand {
            vx_mps: 2.0,
            vy_mps: f64::NAN,
            wz_radps: -3.0,
            ..Default::default()
        };
        let t = twist_of(&cmd, &caps);
        assert_eq!((t.linear.x, t.linear.y, t.angular.z), (0.5, 0.0, -1.2));
        let back = command_of(&t);
        assert_eq!((back.vx_mps, back.wz_radps), (0.5, -1.2));
    }

    #[test]
    fn odometry_and_stamps_go_there_and_back() {
        let o = Odometry {
            x_m: 1.5,
            y_m: -2.0,
            yaw_rad: 2.5,
            ..Default::default()
        };
        let msg = ros_odometry_of(&o, 1_700_000_000_123_456_789, 7);
        let back = odometry_of(&msg).unwrap();
        assert!((back.x_m - 1.5).abs() < 1e-12 && (back.y_m + 2.0).abs() < 1e-12);
        assert!((back.yaw_rad - 2.5).abs() < 1e-12);
        assert_eq!(stamp_ns(&msg.header.stamp), Some(1_700_000_000_123_456_789));
        assert_eq!(stamp_ns(&Time::default()), None);
    }

    #[test]
    fn a_quaternion_is_normalised_and_one_that_is_no_rotation_refused() {
        let o = Odometry {
            yaw_rad: std::f64::consts::FRAC_PI_2,
            ..Default::default()
        };
        let mut msg = ros_odometry_of(&o, 1, 0);
        let q = &mut msg.pose.pose.orientation;
        (q.z, q.w) = (q.z * 2.0, q.w * 2.0);
        let yaw = odometry_of(&msg).unwrap().yaw_rad;
        assert!((yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-12, "{yaw}");
        let q = &mut msg.pose.pose.orientation;
        (q.z, q.w) = (0.0, 0.0);
        assert!(odometry_of(&msg).is_none());
        let q = &mut msg.pose.pose.orientation;
        (q.z, q.w) = (f64::NAN, 1.0);
        assert!(odometry_of(&msg).is_none());
    }

    #[test]
    fn a_scan_goes_there_and_back() {
        let mut raw = RawScan::new(Default::default());
        raw.count = 5;
        raw.angle_min_rad = -1.0;
        raw.angle_increment_rad = 0.5;
        raw.range_min_m = 0.01;
        raw.range_max_m = 10.0;
        raw.ranges_m[..5].copy_from_slice(&[1.0, 2.0, f32::INFINITY, 3.0, 4.0]);
        let msg = laser_of(&raw, 5, 1, 30.0);
        assert_eq!(msg.angle_max, 1.0);
        let mut out = RawScan::new(Default::default());
        scan_into(&msg, &Mount::default(), &mut out);
        assert_eq!(out.ranges(), raw.ranges());
    }
}
