//! The shared-memory contract of pico.
//!
//! Every sample that crosses a process boundary is defined here: fixed-size,
//! `#[repr(C)]`, [`ZeroCopySend`], no pointers and no heap, with a stable,
//! versioned type name (`pico.v1.…`) so that two binaries built from this crate
//! always agree on the type. Bounded collections are plain arrays with a count
//! field; their accessors clamp the count to the capacity, so a corrupt count
//! read from shared memory can never index past the array. Every sample
//! implements [`Validate`], which rejects non-finite numbers and out-of-range
//! enumerations as a typed [`Invalid`] before a process acts on them.
//!
//! Frames: the robot frame has x forward, y left and yaw counter-clockwise; the
//! map frame is the frame of the map JSON. Units are in the field names.
//!
//! Services are named by the typed [`Topic`] constants in [`topics`]; a topic
//! ties a service name to its payload type, so a process cannot open a service
//! with the wrong type by accident.
#![warn(missing_docs)]

mod control;
mod features;
mod header;
mod perception;
pub mod ring;
mod sensors;
mod supervision;
mod system;
mod text;
pub mod topics;
mod world;

pub use control::{
    BaseCommand, DriveMode, DriveTarget, FOLLOW_POINTS, MissionEvent, MissionState,
    arrival_sentence, parse_arrival,
};
pub use features::{
    Corner, CornerKind, Features, Gap, MAX_CORNERS, MAX_GAPS, MAX_SEGMENTS, Segment,
};
pub use header::{Header, TICK_HZ, TICK_S};
pub use perception::{Beam, ConditionedOdometry, ConditionedScan, MAX_TRACKS, Track, Tracks};
pub use sensors::{Odometry, RawScan, SCAN_BEAMS};
pub use supervision::{CONTROL_SERVICE, ControlKind, ControlReply, ControlRequest};
pub use system::{
    AlertKind, Heartbeat, MAX_PEOPLE, RefereeEvent, RefereeKind, SimTruth, SupervisorAlert,
    WorkerHealth,
};
pub use text::Text;
pub use topics::Topic;
pub use world::{
    GENERATION_STALE_TICKS, InitialPose, LOCALISER_VARIANTS, LiveGeneration, LocaliserStatus,
    LocaliserVariant, MAX_BLOCKED, MAX_ROUTE_POINTS, MissionGoal, Pose, Route, RoutePoint,
    RouteStatus, localiser_name,
};

/// Re-exported so that users of the contract need not depend on iceoryx2 directly
/// to name the derive's trait.
pub use iceoryx2::prelude::ZeroCopySend;

/// Why a sample read from shared memory was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Invalid {
    /// A number that must be finite was NaN or infinite; the field is named.
    NonFinite(&'static str),
    /// An enumeration held a value outside its variants; the field is named.
    BadEnum(&'static str),
    /// A count exceeded its capacity; the field is named.
    CountOverCapacity(&'static str),
}

/// Validation of a sample before use.
///
/// A process never acts on a sample that fails validation: the harness counts it
/// and drops it.
pub trait Validate {
    /// Returns `Ok(())` when every number is finite, every enumeration is in
    /// range and every count fits its capacity.
    fn validate(&self) -> Result<(), Invalid>;

    /// The common header of the sample.
    fn header(&self) -> &Header;

    /// The common header, mutable (the harness stamps it on publication).
    fn header_mut(&mut self) -> &mut Header;
}

/// Returns `Err(NonFinite(name))` unless every value is finite.
pub(crate) fn finite(name: &'static str, values: &[f64]) -> Result<(), Invalid> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(Invalid::NonFinite(name))
    }
}

/// Returns `Err(CountOverCapacity(name))` when `count > capacity`.
pub(crate) fn count_fits(name: &'static str, count: u32, capacity: usize) -> Result<(), Invalid> {
    if (count as usize) <= capacity {
        Ok(())
    } else {
        Err(Invalid::CountOverCapacity(name))
    }
}

/// Clamps a count read from shared memory to a capacity.
pub(crate) fn clamp(count: u32, capacity: usize) -> usize {
    (count as usize).min(capacity)
}

/// Implements [`Validate::header`] and [`Validate::header_mut`] for a type with a
/// `header` field.
macro_rules! impl_header {
    () => {
        fn header(&self) -> &$crate::Header {
            &self.header
        }
        fn header_mut(&mut self) -> &mut $crate::Header {
            &mut self.header
        }
    };
}
pub(crate) use impl_header;

/// Declares an enumeration that travels through shared memory as a raw `u32`.
///
/// Samples store the raw value, never the Rust enum: an out-of-range bit
/// pattern in an enum field would be undefined behaviour the moment it is read.
/// `from_raw` turns the raw value back into the enum, or `None`.
macro_rules! wire_enum {
    ($(#[$meta:meta])* $name:ident { $($(#[$vmeta:meta])* $variant:ident = $value:literal,)+ }) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        #[repr(u32)]
        pub enum $name {
            $($(#[$vmeta])* $variant = $value,)+
        }

        impl $name {
            /// Every variant, in declaration order.
            pub const ALL: &'static [$name] = &[$($name::$variant,)+];

            /// The variant with raw value `raw`, if any.
            pub const fn from_raw(raw: u32) -> Option<Self> {
                match raw {
                    $($value => Some($name::$variant),)+
                    _ => None,
                }
            }

            /// The raw value stored in samples.
            pub const fn raw(self) -> u32 {
                self as u32
            }

            /// The variant's name, for logs and the tap.
            pub const fn name(self) -> &'static str {
                match self {
                    $($name::$variant => stringify!($variant),)+
                }
            }
        }

        impl core::fmt::Display for $name {
            fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                f.write_str(self.name())
            }
        }
    };
}
pub(crate) use wire_enum;

impl core::fmt::Display for Invalid {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Invalid::NonFinite(field) => write!(f, "field `{field}` is not a finite number"),
            Invalid::BadEnum(field) => write!(f, "field `{field}` holds no valid variant"),
            Invalid::CountOverCapacity(field) => write!(f, "count `{field}` exceeds its capacity"),
        }
    }
}

impl core::error::Error for Invalid {}
