//! The node harness every pico process runs in.
//!
//! A process's algorithm is a plain library function of its inputs and the time;
//! this crate owns everything around it:
//!
//! - an iceoryx2 node inside the process set's [`Instance`] (a namespace), so
//!   instances never see each other, with dead nodes of the instance cleaned on
//!   start;
//! - typed [`Publisher`]s and [`Subscriber`]s for the [`Topic`]s of
//!   `pico-ipc-types`, each paired with an event service so that a process
//!   blocks until any input arrives or a timeout passes (no busy polling);
//!   quiet subscribers ([`Node::subscribe_quiet`]) are read without waking;
//! - zero copy: a publisher loans a slot the stage writes in place
//!   ([`Publisher::loan`]); a subscriber hands out [`Received`] views of the
//!   samples where they lie;
//! - every received sample validated before use: corrupt ones are counted and
//!   dropped, never handed to the algorithm;
//! - heartbeats on a wall-clock period, whatever the data does;
//! - stages declared ([`stage`]): a stage names its trigger and its other
//!   inputs once, each with a policy, and the harness does the lockstep
//!   gating and keeps the backward edges (built on [`lockstep`]);
//! - an in-memory transport ([`MemoryBus`]) with the same ports, so that a
//!   stage's loop is unit-tested without shared memory ([`Wiring`]);
//! - a graceful stop on SIGINT/SIGTERM and when the supervising parent dies;
//! - strict TOML configuration ([`config`]) and `tracing` logs ([`logging`]).
//!
//! ```no_run
//! use pico_harness::{Flow, Node, NodeArgs};
//! use pico_ipc_types::topics;
//! # fn main() -> Result<(), pico_harness::HarnessError> {
//! let args = NodeArgs::for_tests("demo", "listener");
//! let mut node = Node::new(&args, topics::roles::OTHER)?;
//! let mut scans = node.subscribe(&topics::SCAN)?;
//! node.run(|_wake| {
//!     while let Some(scan) = scans.receive()? {
//!         println!("tick {}", scan.header.tick);
//!     }
//!     Ok::<_, pico_harness::HarnessError>(Flow::Wait)
//! })?;
//! # Ok(())
//! # }
//! ```
#![warn(missing_docs)]

mod args;
pub mod config;
mod error;
mod instance;
pub mod lockstep;
pub mod logging;
mod memory;
mod node;
mod ports;
pub mod private;
mod signals;
pub mod stage;
pub mod watchdog;

pub use args::{ClockMode, MAX_SPIN_US, NodeArgs, ProcessArgs};
pub use error::HarnessError;
pub use instance::{Instance, InstanceError, InstanceLock, MAX_INSTANCE_LEN};
pub use memory::{MemoryBus, Wiring};
pub use node::{Flow, HealthHandle, Node, StopReason, Wake, Waker};
pub use ports::{BORROW_LIMIT, Loan, Payload, Publisher, Received, Subscriber};
pub use signals::StopSignal;

pub use pico_ipc_types::Topic;

/// Why a process's run ended with an error.
#[derive(Debug, thiserror::Error)]
pub enum ProcessError {
    /// An input file (map, point map, …) is unusable: exit status 2. The
    /// message names the file, the field and what was expected.
    #[error("{0}")]
    BadInput(String),
    /// A runtime failure: exit status 1.
    #[error(transparent)]
    Harness(#[from] HarnessError),
}

/// Whether a bench is to run at its small size (`PICO_BENCH_QUICK` set, as
/// `scripts/bench --quick` sets it): `quick` when so, else `full`.
pub fn bench_size<T>(full: T, quick: T) -> T {
    if std::env::var_os("PICO_BENCH_QUICK").is_some() {
        quick
    } else {
        full
    }
}

/// The `main` of a process with a TOML configuration: installs the logs,
/// loads `config` (defaults when `None`), runs `run` with it and turns the
/// outcome into the exit status — 0 when it stops cleanly, 2 for a bad
/// configuration or [`ProcessError::BadInput`] (the error names the file,
/// the key and what was expected), 1 for a runtime error.
pub fn process_main<C, E>(
    config: Option<&std::path::Path>,
    run: impl FnOnce(C) -> Result<(), E>,
) -> std::process::ExitCode
where
    C: serde::de::DeserializeOwned + Default + config::Bounded,
    E: Into<ProcessError>,
{
    logging::init();
    let cfg = match config::load_or_default(config) {
        Ok(c) => c,
        Err(e) => {
            tracing::error!("{e}");
            return std::process::ExitCode::from(2);
        }
    };
    match run(cfg).map_err(Into::into) {
        Ok(()) | Err(ProcessError::Harness(HarnessError::Checked)) => {
            std::process::ExitCode::SUCCESS
        }
        Err(e @ ProcessError::BadInput(_)) => {
            tracing::error!("{e}");
            std::process::ExitCode::from(2)
        }
        Err(e) => {
            tracing::error!("{e}");
            std::process::ExitCode::FAILURE
        }
    }
}
