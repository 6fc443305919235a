//! The other half of a two-way watchdog: workers watch the supervisor, as
//! the supervisor watches them. The supervisor beats on
//! `health/heartbeat` under [`topics::SUPERVISOR_NAME`] every 200 ms; a
//! worker of a real-time set that hears none for [`SUPERVISOR_TIMEOUT`] (the
//! supervisor stopped — SIGSTOP, a terminal's Ctrl-Z — or hung) knows that
//! nobody restarts a crashed worker or enforces the no-stall rule, and drive
//! stops the robot until the beats come back. In lockstep, and for a process
//! no supervisor started, the watch is off.

use crate::{ClockMode, HarnessError, NodeArgs, Subscriber, Wiring};
use pico_ipc_types::{Heartbeat, topics};
use std::time::{Duration, Instant};

/// How long the supervisor may be silent.
pub const SUPERVISOR_TIMEOUT: Duration = Duration::from_secs(1);

/// A worker's watch on its supervisor's heartbeats.
pub struct SupervisorWatch {
    beats: Option<Subscriber<Heartbeat>>,
    /// The last beat heard (or when the watch began).
    last: Instant,
}

impl SupervisorWatch {
    /// A watch for the process of `args` on `w`: on in real time under a
    /// supervisor, off otherwise.
    pub fn new<W: Wiring>(w: &mut W, args: &NodeArgs) -> Result<Self, HarnessError> {
        let on = args.clock == ClockMode::Realtime && args.supervisor_pid.is_some();
        let beats = if on {
            Some(w.subscribe_quiet(&topics::HEARTBEAT)?)
        } else {
            None
        };
        Ok(Self {
            beats,
            #[allow(clippy::disallowed_methods)] // a wall-clock watchdog, in the harness
            last: Instant::now(),
        })
    }

    /// How long the supervisor has been silent, when that is longer than
    /// [`SUPERVISOR_TIMEOUT`]; `None` while it beats (or the watch is off).
    pub fn silent_for(&mut self) -> Result<Option<Duration>, HarnessError> {
        let Some(beats) = self.beats.as_mut() else {
            return Ok(None);
        };
        #[allow(clippy::disallowed_methods)] // a wall-clock watchdog, in the harness
        let now = Instant::now();
        while let Some(b) = beats.receive()? {
            if b.name.as_str() == topics::SUPERVISOR_NAME {
                self.last = now;
            }
        }
        let silent = now.saturating_duration_since(self.last);
        Ok((silent > SUPERVISOR_TIMEOUT).then_some(silent))
    }
}
