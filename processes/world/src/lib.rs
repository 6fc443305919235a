//! The world model of pico: geometry, EMC map files, scenarios and their
//! validation, and the generators of escape rooms and hospitals.
//!
//! Every loader validates once and reports the first problem with the file, the
//! field and what was expected ([`WorldError`]); binaries map it to exit
//! status 2.

pub mod escape;
pub mod geometry;
pub mod grid;
pub mod hospital;
pub mod map;
pub mod noise;
pub mod plan;
pub mod pointmap;
pub mod report;
pub mod scenario;
pub mod standstill;
pub mod svg;

pub use geometry::{Pose2, Rect, Segment, Vec2, passed, wrap_angle};
pub use map::{Cabinet, Map};
pub use noise::NoiseModel;
pub use pico_files::{MAX_INPUT_BYTES, read_text};
pub use pointmap::PointMap;
pub use scenario::{Challenge, Scenario};

use std::path::{Path, PathBuf};

/// PICO's footprint: width across the robot (its y axis), metres.
pub const FOOTPRINT_WIDTH_M: f64 = 0.41;

/// The no-stall rule: PICO may never stand still longer than this, s.
pub const MAX_STANDSTILL_S: f64 = 30.0;
/// PICO's footprint: depth along the robot's x axis, metres.
pub const FOOTPRINT_DEPTH_M: f64 = 0.35;
/// Depth of the region in front of a cabinet's front in which a visit counts
/// (the seed's cabinet path points sit in its middle, 0.2 m from the front).
pub const CABINET_REGION_DEPTH_M: f64 = 0.4;

/// The footprint rectangle of PICO at `pose`.
pub fn footprint(pose: Pose2) -> Rect {
    Rect {
        pose,
        half_x: FOOTPRINT_DEPTH_M / 2.0,
        half_y: FOOTPRINT_WIDTH_M / 2.0,
    }
}

/// A map, point map or scenario that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    /// The file could not be read.
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file's content is wrong; `field` names where (empty when the file
    /// does not parse at all) and `message` what was expected.
    #[error("{}: {}{message}", path.display(), if field.is_empty() { String::new() } else { format!("`{field}`: ") })]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The field, e.g. `cabinets[2]` or `start.yaw`.
        field: String,
        /// What was wrong and what was expected.
        message: String,
    },
}

impl WorldError {
    pub(crate) fn read(path: &Path, source: std::io::Error) -> Self {
        Self::Read {
            path: path.to_owned(),
            source,
        }
    }
    pub(crate) fn invalid(path: &Path, field: &str, message: impl Into<String>) -> Self {
        Self::Invalid {
            path: path.to_owned(),
            field: field.to_owned(),
            message: message.into(),
        }
    }
}
