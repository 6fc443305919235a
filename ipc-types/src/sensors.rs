//! What the robot's hardware (or the simulator standing in for it) publishes.

use crate::{Header, Invalid, Validate, clamp, count_fits, finite, impl_header};
use iceoryx2::prelude::ZeroCopySend;
use zerocopy::{FromBytes, Immutable, IntoBytes, KnownLayout};

/// Number of beams of PICO's laser range finder.
pub const SCAN_BEAMS: usize = 1000;

/// A raw laser scan as the hardware gives it (`sensors/scan`).
///
/// Beam `i` points at `angle_min_rad + i * angle_increment_rad` in the robot
/// frame. A beam without a return reads about 0 m, as on the real PICO. Ranges
/// are *not* validated for finiteness here: conditioning raw data is the
/// perception process's job, and it must cope with anything.
#[derive(Debug, Clone, Copy)]
#[derive(ZeroCopySend, FromBytes, IntoBytes, Immutable, KnownLayout)]
#[repr(C)]
#[type_name("pico.v1.RawScan")]
pub struct RawScan {
    /// Common header.
    pub header: Header,
    /// Angle of beam 0 in the robot frame.
    pub angle_min_rad: f32,
    /// Angle between consecutive beams.
    pub angle_increment_rad: f32,
    /// Shortest range the sensor reports reliably.
    pub range_min_m: f32,
    /// Longest range the sensor reports reliably.
    pub range_max_m: f32,
    /// Number of valid entries in `ranges_m`.
    pub count: u32,
    _pad: u32,
    /// Measured ranges, `count` of them.
    pub ranges_m: [f32; SCAN_BEAMS],
}

const _: () = assert!(core::mem::size_of::<RawScan>() == 4056);

impl RawScan {
    /// An empty scan with PICO's geometry.
    pub const fn new(header: Header) -> Self {
        Self {
            header,
            angle_min_rad: -2.0,
            angle_increment_rad: 4.0 / (SCAN_BEAMS as f32 - 1.0),
            range_min_m: 0.01,
            range_max_m: 10.0,
            count: 0,
            _pad: 0,
            ranges_m: [0.0; SCAN_BEAMS],
        }
    }

    /// The measured ranges; the count is clamped to the capacity.
    pub fn ranges(&self) -> &[f32] {
        &self.ranges_m[..clamp(self.count, SCAN_BEAMS)]
    }

    /// The angle of beam `i` in the robot frame.
    pub fn angle(&self, i: usize) -> f32 {
        self.angle_min_rad + i as f32 * self.angle_increment_rad
    }
}

impl Validate for RawScan {
    fn validate(&self) -> Result<(), Invalid> {
        finite(
            "scan geometry",
            &[
                self.angle_min_rad as f64,
                self.angle_increment_rad as f64,
                self.range_min_m as f64,
                self.range_max_m as f64,
            ],
        )?;
        count_fits("count", self.count, SCAN_BEAMS)
    }
    impl_header!();
}

/// Odometry as the base reports it (`sensors/odometry`): the pose relative to
/// where the base started, with drift.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[derive(ZeroCopySend, FromBytes, IntoBytes, Immutable, KnownLayout)]
#[repr(C)]
#[type_name("pico.v1.Odometry")]
pub struct Odometry {
    /// Common header.
    pub header: Header,
    /// x in the odometry frame (the start pose).
    pub x_m: f64,
    /// y in the odometry frame.
    pub y_m: f64,
    /// Heading in the odometry frame, wrapped to (-π, π].
    pub yaw_rad: f64,
}

const _: () = assert!(core::mem::size_of::<Odometry>() == 56);

impl Validate for Odometry {
    fn validate(&self) -> Result<(), Invalid> {
        finite("odometry pose", &[self.x_m, self.y_m, self.yaw_rad])
    }
    impl_header!();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corrupt_count_is_clamped_and_rejected() {
        let mut scan = RawScan::new(Header::at(1, 0));
        scan.count = 5000;
        assert_eq!(scan.ranges().len(), SCAN_BEAMS);
        assert_eq!(scan.validate(), Err(Invalid::CountOverCapacity("count")));
    }

    #[test]
    fn geometry_covers_minus_two_to_two_rad() {
        let scan = RawScan::new(Header::default());
        assert!((scan.angle(0) + 2.0).abs() < 1e-6);
        assert!((scan.angle(SCAN_BEAMS - 1) - 2.0).abs() < 1e-5);
    }

    #[test]
    fn non_finite_odometry_is_rejected() {
        let odom = Odometry {
            x_m: f64::NAN,
            ..Default::default()
        };
        assert_eq!(odom.validate(), Err(Invalid::NonFinite("odometry pose")));
        assert_eq!(Odometry::default().validate(), Ok(()));
    }
}
