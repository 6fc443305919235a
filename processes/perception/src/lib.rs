//! Perception, the seed's Perception block: conditions the sensor data so that
//! nothing invalid reaches feature detection.
//!
//! - [`condition_scan`]: drops readings that are not returns — non-finite,
//!   no-return readings near 0, the spurious "dust" points within 0.1 m of the
//!   sensor the seed team saw on the real robot, and readings beyond the
//!   trusted range — and converts the rest from polar to cartesian in the robot
//!   frame (x forward, y left).
//! - [`OdometryConditioner`]: unwraps the heading and gives the motion since
//!   the previous tick in the previous robot frame.
//!
//! - [`tracker`]: follows what the laser sees that is small enough to be a
//!   person from scan to scan, with its velocity (`perception/tracks`).
//!
//! All are pure; [`io`] runs them as the `pico-perception` process.

pub mod io;
pub mod tracker;

use pico_ipc_types::{Beam, ConditionedOdometry, ConditionedScan, Odometry, RawScan};
use pico_world::Pose2;
use serde::Deserialize;

/// Perception's parameters (`config/perception.toml`).
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields, default)]
pub struct PerceptionConfig {
    /// Readings at or below this are dust or no-return readings, m.
    pub min_range_m: f32,
    /// Readings beyond this are not trusted, m (the LRF's nominal 10 m).
    pub max_range_m: f32,
}

impl pico_harness::config::Bounded for PerceptionConfig {
    fn ranges() -> Vec<pico_harness::config::Range> {
        use pico_harness::config::range;
        vec![
            range("min-range-m", 0.0, 10.0),
            range("max-range-m", 0.01, 100.0),
        ]
    }
}

impl Default for PerceptionConfig {
    fn default() -> Self {
        Self {
            min_range_m: 0.1,
            max_range_m: 10.0,
        }
    }
}

/// Conditions a raw scan into `out`: only valid returns, in beam order,
/// cartesian in the robot frame. Never panics, whatever the input holds.
/// A process conditioning scan after scan uses a [`ScanConditioner`], which
/// keeps the beams' directions.
pub fn condition_scan(raw: &RawScan, cfg: &PerceptionConfig, out: &mut ConditionedScan) {
    ScanConditioner::default().condition(raw, cfg, out);
}

/// [`condition_scan`] for a stream of scans: each beam's direction (the sine
/// and cosine of its angle) is computed once for as long as the scans' angle
/// start and increment stay the same, which they do on one laser; a longer
/// scan adds the directions of its further beams.
#[derive(Debug, Clone, Default)]
pub struct ScanConditioner {
    /// The bits of the angle start and increment the directions are for.
    key: Option<(u32, u32)>,
    /// Beam i's (sin, cos), for as many beams as a scan has had.
    dirs: Vec<(f32, f32)>,
}

impl ScanConditioner {
    /// Conditions `raw` into `out`, exactly as [`condition_scan`] does.
    pub fn condition(&mut self, raw: &RawScan, cfg: &PerceptionConfig, out: &mut ConditionedScan) {
        *out = ConditionedScan::new(raw.header);
        out.angle_min_rad = raw.angle_min_rad;
        out.angle_increment_rad = raw.angle_increment_rad;
        let max = cfg
            .max_range_m
            .min(if raw.range_max_m.is_finite() && raw.range_max_m > 0.0 {
                raw.range_max_m
            } else {
                cfg.max_range_m
            });
        let ranges = raw.ranges();
        let key = (
            raw.angle_min_rad.to_bits(),
            raw.angle_increment_rad.to_bits(),
        );
        if self.key != Some(key) {
            self.key = Some(key);
            self.dirs.clear();
        }
        for i in self.dirs.len()..ranges.len() {
            self.dirs.push(raw.angle(i).sin_cos());
        }
        let mut filtered = 0u32;
        for (i, (&r, &(s, c))) in ranges.iter().zip(&self.dirs).enumerate() {
            if !(r.is_finite() && r > cfg.min_range_m && r <= max) {
                filtered += 1;
                continue;
            }
            if !(s.is_finite() && c.is_finite()) {
                filtered += 1;
                continue;
            }
            out.push(Beam {
                x_m: r * c,
                y_m: r * s,
                range_m: r,
                index: i as u32,
            });
        }
        out.filtered = filtered;
    }
}

/// Unwraps odometry headings and computes per-tick motion.
#[derive(Debug, Clone, Default)]
pub struct OdometryConditioner {
    last: Option<(f64, f64, f64)>,
    unwrapped: f64,
}

impl OdometryConditioner {
    /// A conditioner that has seen nothing yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Conditions one odometry sample: the first gives zero motion.
    pub fn condition(&mut self, odo: &Odometry) -> ConditionedOdometry {
        let (x, y, yaw) = (odo.x_m, odo.y_m, odo.yaw_rad);
        let (dx, dy, dyaw) = match self.last {
            None => {
                self.unwrapped = yaw;
                (0.0, 0.0, 0.0)
            }
            Some((lx, ly, lyaw)) => {
                // The motion in the previous robot frame.
                let step = Pose2::new(lx, ly, lyaw).delta_to(&Pose2::new(x, y, yaw));
                self.unwrapped += step.yaw;
                (step.p.x, step.p.y, step.yaw)
            }
        };
        self.last = Some((x, y, yaw));
        ConditionedOdometry {
            header: odo.header,
            x_m: x,
            y_m: y,
            yaw_rad: self.unwrapped,
            dx_m: dx,
            dy_m: dy,
            dyaw_rad: dyaw,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pico_ipc_types::{Header, SCAN_BEAMS};
    use proptest::prelude::*;

    fn raw(ranges: &[f32]) -> RawScan {
        let mut s = RawScan::new(Header::at(3, 0));
        s.count = ranges.len() as u32;
        s.ranges_m[..ranges.len()].copy_from_slice(ranges);
        s
    }

    #[test]
    fn invalid_readings_are_dropped_and_valid_ones_converted() {
        let mut r = vec![2.0f32; SCAN_BEAMS];
        r[0] = 0.0; // no return
        r[1] = 0.05; // dust
        r[2] = f32::NAN;
        r[3] = 11.0; // beyond range
        r[4] = f32::NEG_INFINITY;
        r[5] = -1.0;
        let mut out = ConditionedScan::new(Header::default());
        condition_scan(&raw(&r), &PerceptionConfig::default(), &mut out);
        assert_eq!(out.filtered, 6);
        assert_eq!(out.beams().len(), SCAN_BEAMS - 6);
        assert_eq!(out.header.tick, 3);
        // Beam 500 points (almost) straight ahead.
        let b = out.beams().iter().find(|b| b.index == 500).unwrap();
        let a = -2.0 + 500.0 * 4.0 / 999.0;
        assert!(
            (b.x_m - 2.0 * f32::cos(a)).abs() < 1e-5 && (b.y_m - 2.0 * f32::sin(a)).abs() < 1e-5
        );
    }

    #[test]
    fn a_conditioner_kept_across_scans_gives_what_each_scan_alone_does() {
        // Scans of two lasers in turn, of different lengths: the kept
        // directions follow the angles and are extended as scans grow.
        let mut kept = ScanConditioner::default();
        for k in 0..6u8 {
            let n = [10, SCAN_BEAMS, 300, SCAN_BEAMS, 0, 999][usize::from(k)];
            let ranges: Vec<f32> = (0..n).map(|i| 0.05 + (i % 97) as f32 * 0.11).collect();
            let mut s = raw(&ranges);
            if k % 2 == 1 {
                s.angle_min_rad = -1.5;
                s.angle_increment_rad = 3.0 / 700.0;
            }
            let (mut a, mut b) = (
                ConditionedScan::new(Header::default()),
                ConditionedScan::new(Header::default()),
            );
            kept.condition(&s, &PerceptionConfig::default(), &mut a);
            condition_scan(&s, &PerceptionConfig::default(), &mut b);
            assert_eq!(a.filtered, b.filtered, "scan {k}");
            assert_eq!(a.beams().len(), b.beams().len(), "scan {k}");
            for (x, y) in a.beams().iter().zip(b.beams()) {
                assert_eq!(
                    (x.x_m.to_bits(), x.y_m.to_bits(), x.index),
                    (y.x_m.to_bits(), y.y_m.to_bits(), y.index),
                    "scan {k}"
                );
            }
        }
    }

    #[test]
    fn odometry_is_unwrapped_and_deltas_are_in_the_previous_frame() {
        let mut c = OdometryConditioner::new();
        let odo = |x: f64, y: f64, yaw: f64| Odometry {
            header: Header::default(),
            x_m: x,
            y_m: y,
            yaw_rad: yaw,
        };
        assert_eq!(c.condition(&odo(0.0, 0.0, 3.1)).dyaw_rad, 0.0);
        // Crossing +π: the wrapped heading jumps, the unwrapped one does not.
        let o = c.condition(&odo(0.0, 0.0, -3.1));
        assert!((o.dyaw_rad - (2.0 * std::f64::consts::PI - 6.2)).abs() < 1e-9);
        assert!(o.yaw_rad > 3.1);
        // Facing -x (yaw ≈ π), moving to -x is forward motion.
        let mut c = OdometryConditioner::new();
        c.condition(&odo(1.0, 1.0, std::f64::consts::PI));
        let o = c.condition(&odo(0.9, 1.0, std::f64::consts::PI));
        assert!((o.dx_m - 0.1).abs() < 1e-9 && o.dy_m.abs() < 1e-9);
    }

    proptest! {
        /// Conditioning never panics and never yields a non-finite or out-of-range point.
        #[test]
        fn arbitrary_scans_condition_to_finite_points(ranges in proptest::collection::vec(proptest::num::f32::ANY, 0..SCAN_BEAMS), count in 0u32..5000) {
            let mut s = raw(&ranges);
            s.count = count;
            let mut out = ConditionedScan::new(Header::default());
            condition_scan(&s, &PerceptionConfig::default(), &mut out);
            prop_assert!(out.beams().len() <= SCAN_BEAMS);
            for b in out.beams() {
                prop_assert!(b.x_m.is_finite() && b.y_m.is_finite());
                prop_assert!(b.range_m > 0.1 && b.range_m <= 10.0);
            }
        }
    }
}

#[cfg(test)]
mod range_tests {
    #[test]
    fn every_number_has_a_range() {
        let gaps = pico_harness::config::range_gaps::<super::PerceptionConfig>();
        assert!(gaps.is_empty(), "{gaps:#?}");
    }
}
