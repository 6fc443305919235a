//! What the perception process publishes: conditioned laser data and odometry.

use crate::{Header, Invalid, SCAN_BEAMS, Validate, clamp, count_fits, finite, impl_header};
use iceoryx2::prelude::ZeroCopySend;
use zerocopy::{FromBytes, Immutable, IntoBytes, KnownLayout};

/// One valid laser return in the robot frame.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[derive(ZeroCopySend, FromBytes, IntoBytes, Immutable, KnownLayout)]
#[repr(C)]
#[type_name("pico.v1.Beam")]
pub struct Beam {
    /// x in the robot frame.
    pub x_m: f32,
    /// y in the robot frame.
    pub y_m: f32,
    /// Measured range.
    pub range_m: f32,
    /// Beam index in the raw scan (gaps in the indices are filtered beams).
    pub index: u32,
}

/// The filtered, cartesian scan (`perception/scan`): only valid returns, in
/// beam order.
#[derive(Debug, Clone, Copy)]
#[derive(ZeroCopySend, FromBytes, IntoBytes, Immutable, KnownLayout)]
#[repr(C)]
#[type_name("pico.v1.ConditionedScan")]
pub struct ConditionedScan {
    /// Common header.
    pub header: Header,
    /// Angle of raw beam 0 in the robot frame.
    pub angle_min_rad: f32,
    /// Angle between consecutive raw beams.
    pub angle_increment_rad: f32,
    /// Number of valid entries in `beams`.
    pub count: u32,
    /// Number of raw beams dropped by the filter.
    pub filtered: u32,
    /// The valid returns, `count` of them.
    pub beams: [Beam; SCAN_BEAMS],
}

const _: () = assert!(core::mem::size_of::<ConditionedScan>() == 16_048);

impl ConditionedScan {
    /// An empty conditioned scan.
    pub const fn new(header: Header) -> Self {
        Self {
            header,
            angle_min_rad: -2.0,
            angle_increment_rad: 4.0 / (SCAN_BEAMS as f32 - 1.0),
            count: 0,
            filtered: 0,
            beams: [Beam {
                x_m: 0.0,
                y_m: 0.0,
                range_m: 0.0,
                index: 0,
            }; SCAN_BEAMS],
        }
    }

    /// The valid returns; the count is clamped to the capacity.
    pub fn beams(&self) -> &[Beam] {
        &self.beams[..clamp(self.count, SCAN_BEAMS)]
    }

    /// Appends a return; returns `false` when full.
    pub fn push(&mut self, beam: Beam) -> bool {
        let n = clamp(self.count, SCAN_BEAMS);
        if n == SCAN_BEAMS {
            return false;
        }
        self.beams[n] = beam;
        self.count = n as u32 + 1;
        true
    }
}

impl Validate for ConditionedScan {
    fn validate(&self) -> Result<(), Invalid> {
        count_fits("count", self.count, SCAN_BEAMS)?;
        finite(
            "scan geometry",
            &[self.angle_min_rad as f64, self.angle_increment_rad as f64],
        )?;
        for b in self.beams() {
            finite("beam", &[b.x_m as f64, b.y_m as f64, b.range_m as f64])?;
        }
        Ok(())
    }
    impl_header!();
}

/// Conditioned odometry (`perception/odometry`): unwrapped heading and the motion
/// since the previous tick.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[derive(ZeroCopySend, FromBytes, IntoBytes, Immutable, KnownLayout)]
#[repr(C)]
#[type_name("pico.v1.ConditionedOdometry")]
pub struct ConditionedOdometry {
    /// Common header.
    pub header: Header,
    /// x in the odometry frame.
    pub x_m: f64,
    /// y in the odometry frame.
    pub y_m: f64,
    /// Heading in the odometry frame, unwrapped (continuous, not limited to ±π).
    pub yaw_rad: f64,
    /// Forward motion since the previous tick, in the previous robot frame.
    pub dx_m: f64,
    /// Leftward motion since the previous tick, in the previous robot frame.
    pub dy_m: f64,
    /// Rotation since the previous tick.
    pub dyaw_rad: f64,
}

const _: () = assert!(core::mem::size_of::<ConditionedOdometry>() == 80);

impl Validate for ConditionedOdometry {
    fn validate(&self) -> Result<(), Invalid> {
        finite(
            "odometry",
            &[
                self.x_m,
                self.y_m,
                self.yaw_rad,
                self.dx_m,
                self.dy_m,
                self.dyaw_rad,
            ],
        )
    }
    impl_header!();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn push_stops_at_capacity_and_nan_beams_are_rejected() {
        let mut scan = ConditionedScan::new(Header::default());
        for i in 0..SCAN_BEAMS {
            assert!(scan.push(Beam {
                index: i as u32,
                ..Default::default()
            }));
        }
        assert!(!scan.push(Beam::default()));
        assert_eq!(scan.beams().len(), SCAN_BEAMS);
        assert_eq!(scan.validate(), Ok(()));
        scan.beams[3].x_m = f32::INFINITY;
        assert_eq!(scan.validate(), Err(Invalid::NonFinite("beam")));
    }
}

/// How many moving-object tracks a [`Tracks`] sample carries.
pub const MAX_TRACKS: usize = 16;

/// One tracked object the laser sees (a person, a box that moves): where it
/// is and how it moves, in the robot frame of the scan it was last seen in.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[derive(ZeroCopySend, FromBytes, IntoBytes, Immutable, KnownLayout)]
#[repr(C)]
#[type_name("pico.v1.Track")]
pub struct Track {
    /// Centre x in the robot frame, m.
    pub x_m: f32,
    /// Centre y in the robot frame, m.
    pub y_m: f32,
    /// Velocity over the ground along the robot's x axis, m/s.
    pub vx_mps: f32,
    /// Velocity over the ground along the robot's y axis, m/s.
    pub vy_mps: f32,
    /// Radius of the circle that holds what is seen of it, m.
    pub radius_m: f32,
    /// How many scans it has been seen in.
    pub age: u32,
    /// 1 when it has been seen moving (it went some way: a person, also
    /// while standing now), else 0; the velocity says whether it goes on.
    pub moving: u32,
    /// Its id, the same from scan to scan.
    pub id: u32,
}

/// The objects the laser sees that are small enough to be people and
/// boxes, tracked from scan to scan (`perception/tracks`).
#[derive(Debug, Clone, Copy, PartialEq)]
#[derive(ZeroCopySend, FromBytes, IntoBytes, Immutable, KnownLayout)]
#[repr(C)]
#[type_name("pico.v1.Tracks")]
pub struct Tracks {
    /// Common header (the scan's tick).
    pub header: Header,
    /// Number of valid entries in `tracks`.
    pub count: u32,
    /// Explicit padding (zero).
    pub _pad: u32,
    /// The tracks, `count` of them, moving ones first.
    pub tracks: [Track; MAX_TRACKS],
}

const _: () = assert!(core::mem::size_of::<Tracks>() == 32 + 8 + 32 * MAX_TRACKS);

impl Tracks {
    /// No tracks.
    pub const fn new(header: Header) -> Self {
        Self {
            header,
            count: 0,
            _pad: 0,
            tracks: [Track {
                x_m: 0.0,
                y_m: 0.0,
                vx_mps: 0.0,
                vy_mps: 0.0,
                radius_m: 0.0,
                age: 0,
                moving: 0,
                id: 0,
            }; MAX_TRACKS],
        }
    }

    /// The valid tracks.
    pub fn tracks(&self) -> &[Track] {
        &self.tracks[..clamp(self.count, MAX_TRACKS)]
    }

    /// The ones seen moving.
    pub fn moving(&self) -> impl Iterator<Item = &Track> {
        self.tracks().iter().filter(|t| t.moving != 0)
    }
}

impl Validate for Tracks {
    fn validate(&self) -> Result<(), Invalid> {
        count_fits("count", self.count, MAX_TRACKS)?;
        for t in self.tracks() {
            finite(
                "track",
                &[
                    t.x_m as f64,
                    t.y_m as f64,
                    t.vx_mps as f64,
                    t.vy_mps as f64,
                    t.radius_m as f64,
                ],
            )?;
        }
        Ok(())
    }
    impl_header!();
}
