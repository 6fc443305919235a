//! Health, supervision and the simulator's referee.

use crate::{Header, Invalid, Text, Validate, clamp, count_fits, finite, impl_header, wire_enum};
use iceoryx2::prelude::ZeroCopySend;
use zerocopy::{FromBytes, Immutable, IntoBytes, KnownLayout};

/// Capacity of [`SimTruth::people`].
pub const MAX_PEOPLE: usize = 8;

wire_enum! {
    /// A worker's own view of its health.
    WorkerHealth {
        /// Started, not yet handling data.
        Starting = 0,
        /// Handling data.
        Running = 1,
        /// Stopping on request.
        Stopping = 2,
        /// Running, but something outside the set it relies on is down (a
        /// robot bridge that lost its ROS master): `pico status` says so.
        Degraded = 3,
    }
}

/// A liveness beat (`health/heartbeat`), sent by every process on a wall-clock
/// period whether or not data flows.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
#[derive(ZeroCopySend, FromBytes, IntoBytes, Immutable, KnownLayout)]
#[repr(C)]
#[type_name("pico.v1.Heartbeat")]
pub struct Heartbeat {
    /// Common header (`tick` = the last tick the worker handled).
    pub header: Header,
    /// The worker's name in its process set.
    pub name: Text<32>,
    /// A raw [`WorkerHealth`].
    pub health_raw: u32,
    /// Samples dropped because they failed validation, since start.
    pub rejected: u32,
    /// Explicit padding (zero), so that the sample has no uninitialised bytes.
    pub _pad: [u8; 4],
    /// Steps (ticks handled) since start.
    pub steps: u64,
    /// Samples published since start.
    pub published: u64,
}

impl Heartbeat {
    /// The worker's health, or `BadEnum`.
    pub fn health(&self) -> Result<WorkerHealth, Invalid> {
        WorkerHealth::from_raw(self.health_raw).ok_or(Invalid::BadEnum("worker health"))
    }
}

const _: () = assert!(core::mem::size_of::<Heartbeat>() == 96);

impl Validate for Heartbeat {
    fn validate(&self) -> Result<(), Invalid> {
        self.health().map(|_| ())
    }
    impl_header!();
}

wire_enum! {
    /// What the supervisor alerts about.
    AlertKind {
        /// The robot has stood still past the warning threshold: recover.
        Standstill = 0,
        /// Standing still persists: the supervisor escalates (restart, recovery motion).
        StandstillEscalated = 1,
        /// The standstill is over.
        Cleared = 2,
        /// A worker was restarted.
        WorkerRestarted = 3,
    }
}

/// A supervisor alert (`supervisor/alert`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[derive(ZeroCopySend, FromBytes, IntoBytes, Immutable, KnownLayout)]
#[repr(C)]
#[type_name("pico.v1.SupervisorAlert")]
pub struct SupervisorAlert {
    /// Common header.
    pub header: Header,
    /// A raw [`AlertKind`].
    pub kind_raw: u32,
    /// How long the robot has stood still, sim time.
    pub standstill_s: f32,
    /// Human-readable detail.
    pub text: Text<96>,
    /// Explicit padding (zero), so that the sample has no uninitialised bytes.
    pub _pad: [u8; 4],
}

impl SupervisorAlert {
    /// The alert's kind, or `BadEnum`.
    pub fn kind(&self) -> Result<AlertKind, Invalid> {
        AlertKind::from_raw(self.kind_raw).ok_or(Invalid::BadEnum("alert kind"))
    }
}

const _: () = assert!(core::mem::size_of::<SupervisorAlert>() == 144);

impl Validate for SupervisorAlert {
    fn validate(&self) -> Result<(), Invalid> {
        finite("standstill", &[self.standstill_s as f64])?;
        self.kind().map(|_| ())
    }
    impl_header!();
}

/// The simulator's ground truth (`sim/truth`). For the referee, the tap and
/// tests only: no robot process may read it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[derive(ZeroCopySend, FromBytes, IntoBytes, Immutable, KnownLayout)]
#[repr(C)]
#[type_name("pico.v1.SimTruth")]
pub struct SimTruth {
    /// Common header.
    pub header: Header,
    /// True x in the map frame.
    pub x_m: f64,
    /// True y in the map frame.
    pub y_m: f64,
    /// True heading in the map frame.
    pub yaw_rad: f64,
    /// True forward velocity.
    pub vx_mps: f32,
    /// True leftward velocity.
    pub vy_mps: f32,
    /// True rotation rate.
    pub wz_radps: f32,
    /// Number of valid entries in `people`.
    pub people_count: u32,
    /// People's positions in the map frame.
    pub people: [[f32; 2]; MAX_PEOPLE],
}

impl SimTruth {
    /// The people; the count is clamped to the capacity.
    pub fn people(&self) -> &[[f32; 2]] {
        &self.people[..clamp(self.people_count, MAX_PEOPLE)]
    }
}

const _: () = assert!(core::mem::size_of::<SimTruth>() == 136);

impl Validate for SimTruth {
    fn validate(&self) -> Result<(), Invalid> {
        count_fits("people_count", self.people_count, MAX_PEOPLE)?;
        finite("truth", &[self.x_m, self.y_m, self.yaw_rad])
    }
    impl_header!();
}

wire_enum! {
    /// What the referee saw.
    RefereeKind {
        /// The footprint touched something solid.
        Bump = 0,
        /// A cabinet visit was accepted (`value` = the cabinet).
        CabinetVisited = 1,
        /// The robot crossed the finish line.
        Escaped = 2,
        /// The standstill rule was broken (`value` = seconds).
        StandstillViolation = 3,
        /// The run ended (`text` = the outcome).
        RunEnded = 4,
    }
}

/// A referee event (`sim/referee`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[derive(ZeroCopySend, FromBytes, IntoBytes, Immutable, KnownLayout)]
#[repr(C)]
#[type_name("pico.v1.RefereeEvent")]
pub struct RefereeEvent {
    /// Common header.
    pub header: Header,
    /// A raw [`RefereeKind`].
    pub kind_raw: u32,
    /// A value whose meaning depends on the kind.
    pub value: f32,
    /// Where it happened (map frame).
    pub x_m: f32,
    /// Where it happened (map frame).
    pub y_m: f32,
    /// Human-readable detail.
    pub text: Text<96>,
    /// Explicit padding (zero), so that the sample has no uninitialised bytes.
    pub _pad: [u8; 4],
}

impl RefereeEvent {
    /// The event's kind, or `BadEnum`.
    pub fn kind(&self) -> Result<RefereeKind, Invalid> {
        RefereeKind::from_raw(self.kind_raw).ok_or(Invalid::BadEnum("referee kind"))
    }
}

const _: () = assert!(core::mem::size_of::<RefereeEvent>() == 152);

impl Validate for RefereeEvent {
    fn validate(&self) -> Result<(), Invalid> {
        finite(
            "referee event",
            &[self.value as f64, self.x_m as f64, self.y_m as f64],
        )?;
        self.kind().map(|_| ())
    }
    impl_header!();
}
