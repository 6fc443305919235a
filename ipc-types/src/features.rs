//! What the detection process publishes: walls, corners and gaps in the robot frame.

use crate::{Header, Invalid, Validate, clamp, count_fits, finite, impl_header, wire_enum};
use iceoryx2::prelude::ZeroCopySend;
use zerocopy::{FromBytes, Immutable, IntoBytes, KnownLayout};

/// Capacity of [`Features::segments`].
pub const MAX_SEGMENTS: usize = 128;
/// Capacity of [`Features::corners`].
pub const MAX_CORNERS: usize = 64;
/// Capacity of [`Features::gaps`].
pub const MAX_GAPS: usize = 16;

/// A fitted wall segment in the robot frame.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[derive(ZeroCopySend, FromBytes, IntoBytes, Immutable, KnownLayout)]
#[repr(C)]
#[type_name("pico.v1.Segment")]
pub struct Segment {
    /// Start point x (the end with the lower beam index).
    pub x0_m: f32,
    /// Start point y.
    pub y0_m: f32,
    /// End point x.
    pub x1_m: f32,
    /// End point y.
    pub y1_m: f32,
    /// Number of scan points supporting the segment.
    pub inliers: u32,
    /// RANSAC score in 0..1 (the seed's normalised (t − d)/t sum).
    pub score: f32,
}

impl Corner {
    /// The corner's kind, or `BadEnum` when shared memory holds garbage.
    pub fn kind(&self) -> Result<CornerKind, Invalid> {
        CornerKind::from_raw(self.kind_raw).ok_or(Invalid::BadEnum("corner kind"))
    }
}

impl Segment {
    /// Length of the segment.
    pub fn length_m(&self) -> f32 {
        (self.x1_m - self.x0_m).hypot(self.y1_m - self.y0_m)
    }
}

wire_enum! {
    /// How a corner looks from the robot.
    CornerKind {
        /// Pointing towards the robot (an outside corner, e.g. a door post).
        Convex = 0,
        /// Pointing away from the robot (an inside corner of a room).
        Concave = 1,
    }
}

/// A corner where two fitted segments meet, in the robot frame.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[derive(ZeroCopySend, FromBytes, IntoBytes, Immutable, KnownLayout)]
#[repr(C)]
#[type_name("pico.v1.Corner")]
pub struct Corner {
    /// x in the robot frame.
    pub x_m: f32,
    /// y in the robot frame.
    pub y_m: f32,
    /// Convex or concave, as a raw [`CornerKind`] value (read it with [`Corner::kind`]).
    pub kind_raw: u32,
    /// Index of the first of the two segments meeting here.
    pub segment: u32,
}

/// An opening between two wall ends wide enough to be a doorway, robot frame.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[derive(ZeroCopySend, FromBytes, IntoBytes, Immutable, KnownLayout)]
#[repr(C)]
#[type_name("pico.v1.Gap")]
pub struct Gap {
    /// First end x.
    pub x0_m: f32,
    /// First end y.
    pub y0_m: f32,
    /// Second end x.
    pub x1_m: f32,
    /// Second end y.
    pub y1_m: f32,
}

impl Gap {
    /// Width of the opening.
    pub fn width_m(&self) -> f32 {
        (self.x1_m - self.x0_m).hypot(self.y1_m - self.y0_m)
    }
}

/// Walls, corners and gaps found in one scan (`detection/features`).
#[derive(Debug, Clone, Copy)]
#[derive(ZeroCopySend, FromBytes, IntoBytes, Immutable, KnownLayout)]
#[repr(C)]
#[type_name("pico.v1.Features")]
pub struct Features {
    /// Common header.
    pub header: Header,
    /// Number of valid entries in `segments`.
    pub segment_count: u32,
    /// Number of valid entries in `corners`.
    pub corner_count: u32,
    /// Number of valid entries in `gaps`.
    pub gap_count: u32,
    /// Number of dead spots (occluded stretches) seen.
    pub dead_spots: u32,
    /// Fitted segments.
    pub segments: [Segment; MAX_SEGMENTS],
    /// Corners.
    pub corners: [Corner; MAX_CORNERS],
    /// Doorway-sized gaps.
    pub gaps: [Gap; MAX_GAPS],
}

const _: () = assert!(core::mem::size_of::<Features>() == 4400);

impl Features {
    /// No features.
    pub const fn new(header: Header) -> Self {
        Self {
            header,
            segment_count: 0,
            corner_count: 0,
            gap_count: 0,
            dead_spots: 0,
            segments: [Segment {
                x0_m: 0.0,
                y0_m: 0.0,
                x1_m: 0.0,
                y1_m: 0.0,
                inliers: 0,
                score: 0.0,
            }; MAX_SEGMENTS],
            corners: [Corner {
                x_m: 0.0,
                y_m: 0.0,
                kind_raw: 0,
                segment: 0,
            }; MAX_CORNERS],
            gaps: [Gap {
                x0_m: 0.0,
                y0_m: 0.0,
                x1_m: 0.0,
                y1_m: 0.0,
            }; MAX_GAPS],
        }
    }

    /// The segments; the count is clamped to the capacity.
    pub fn segments(&self) -> &[Segment] {
        &self.segments[..clamp(self.segment_count, MAX_SEGMENTS)]
    }

    /// The corners; the count is clamped to the capacity.
    pub fn corners(&self) -> &[Corner] {
        &self.corners[..clamp(self.corner_count, MAX_CORNERS)]
    }

    /// The gaps; the count is clamped to the capacity.
    pub fn gaps(&self) -> &[Gap] {
        &self.gaps[..clamp(self.gap_count, MAX_GAPS)]
    }
}

impl Validate for Features {
    fn validate(&self) -> Result<(), Invalid> {
        count_fits("segment_count", self.segment_count, MAX_SEGMENTS)?;
        count_fits("corner_count", self.corner_count, MAX_CORNERS)?;
        count_fits("gap_count", self.gap_count, MAX_GAPS)?;
        for s in self.segments() {
            finite(
                "segment",
                &[s.x0_m as f64, s.y0_m as f64, s.x1_m as f64, s.y1_m as f64],
            )?;
        }
        for c in self.corners() {
            finite("corner", &[c.x_m as f64, c.y_m as f64])?;
            c.kind()?;
        }
        for g in self.gaps() {
            finite(
                "gap",
                &[g.x0_m as f64, g.y0_m as f64, g.x1_m as f64, g.y1_m as f64],
            )?;
        }
        Ok(())
    }
    impl_header!();
}
