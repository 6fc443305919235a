//! The header every sample starts with.

use iceoryx2::prelude::ZeroCopySend;
use zerocopy::{FromBytes, Immutable, IntoBytes, KnownLayout};

/// The common header of every sample.
///
/// `tick` is the simulator step the sample derives from (in real time, the tick
/// of the scan it was computed from); `stamp_ns` is the robot clock at that tick.
/// `source` is the publishing role (see `topics::roles`), `pid` the publishing
/// OS process, useful to tell a restarted worker from its predecessor.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
#[derive(ZeroCopySend, FromBytes, IntoBytes, Immutable, KnownLayout)]
#[repr(C)]
#[type_name("pico.v1.Header")]
pub struct Header {
    /// Per-publisher sequence number, starting at 1.
    pub seq: u64,
    /// The simulator tick this sample derives from.
    pub tick: u64,
    /// The robot clock at `tick`, in nanoseconds since the run started.
    pub stamp_ns: u64,
    /// The publishing role (a `topics::roles` constant).
    pub source: u32,
    /// The OS process id of the publisher.
    pub pid: u32,
}

const _: () = assert!(core::mem::size_of::<Header>() == 32);

impl Header {
    /// A header for `tick` at `stamp_ns`; the harness fills `seq`, `source` and `pid`.
    pub const fn at(tick: u64, stamp_ns: u64) -> Self {
        Self {
            seq: 0,
            tick,
            stamp_ns,
            source: 0,
            pid: 0,
        }
    }

    /// The robot clock in seconds.
    pub fn stamp_s(&self) -> f64 {
        self.stamp_ns as f64 * 1e-9
    }
}

/// Ticks per second of a set's clock: the laser's rate, and the simulator's
/// step. `Header::tick` counts them.
pub const TICK_HZ: f64 = 30.0;

/// The time of one tick, s.
pub const TICK_S: f64 = 1.0 / TICK_HZ;
