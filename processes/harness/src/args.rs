//! The command-line options every process shares.

use std::time::Duration;

/// Which clock drives the process set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ClockMode {
    /// The simulator owns the clock: tick k+1 starts only when the base command
    /// for tick k has arrived (tests, campaigns; deterministic).
    Lockstep,
    /// The base publishes at its own rate (30 Hz); workers run on arrival of data.
    Realtime,
}

/// Options shared by every pico process, flattened into each process's CLI.
/// The supervisor passes them as environment variables.
#[derive(Debug, Clone, clap::Args)]
pub struct NodeArgs {
    /// The process set's instance (namespace).
    #[arg(long, env = "PICO_INSTANCE", default_value = "default")]
    pub instance: String,
    /// This worker's name in its process set (defaults to the process's own name).
    #[arg(long = "worker-name", env = "PICO_WORKER")]
    pub worker_name: Option<String>,
    /// Which clock drives the set.
    #[arg(long, env = "PICO_CLOCK", value_enum, default_value = "lockstep")]
    pub clock: ClockMode,
    /// Heartbeat period in milliseconds (0: publish no heartbeats at all).
    #[arg(long, env = "PICO_HEARTBEAT_MS", default_value_t = 100)]
    pub heartbeat_ms: u64,
    /// PID of the supervising parent; the process stops when that parent dies.
    #[arg(long, env = "PICO_SUPERVISOR_PID")]
    pub supervisor_pid: Option<u32>,
    /// Check the configuration and every input file, then exit (0 when all
    /// are valid, 2 when one is not) without joining the instance; `pico
    /// run` and `pico up` check every worker so before starting any.
    #[arg(long, env = "PICO_CHECK")]
    pub check: bool,
    /// The set's no-stall thresholds (`supervision.standstill-warn-s` and
    /// `-escalate-s`), handed to every worker by the supervisor: drive
    /// judges standing still by the same rule.
    #[arg(long, env = "PICO_STANDSTILL_WARN_S", default_value_t = 15.0)]
    pub standstill_warn_s: f64,
    /// See `standstill_warn_s`.
    #[arg(long, env = "PICO_STANDSTILL_ESCALATE_S", default_value_t = 20.0)]
    pub standstill_escalate_s: f64,
    /// In lockstep, how long a stage's wait polls its inputs, yielding the
    /// CPU between polls, before it blocks, in microseconds (0: block at
    /// once). Faster for one run on an otherwise idle machine, slower for
    /// runs side by side (`pico run --spin-us`).
    #[arg(long, env = "PICO_LOCKSTEP_SPIN_US", default_value_t = 0)]
    #[arg(value_parser = clap::value_parser!(u64).range(0..=MAX_SPIN_US))]
    pub lockstep_spin_us: u64,
}

/// The longest lockstep spin a process accepts, µs.
pub const MAX_SPIN_US: u64 = 100_000;

impl NodeArgs {
    /// Options for a test or tool: instance `instance`, worker `name`, lockstep.
    pub fn for_tests(instance: &str, name: &str) -> Self {
        Self {
            instance: instance.to_owned(),
            worker_name: Some(name.to_owned()),
            clock: ClockMode::Lockstep,
            heartbeat_ms: 100,
            supervisor_pid: None,
            check: false,
            standstill_warn_s: 15.0,
            standstill_escalate_s: 20.0,
            lockstep_spin_us: 0,
        }
    }

    /// The heartbeat period.
    pub fn heartbeat_period(&self) -> Duration {
        // A silent node still wakes on this period to check for stop requests.
        Duration::from_millis(if self.heartbeat_ms == 0 {
            100
        } else {
            self.heartbeat_ms
        })
    }
}

/// The command line of a process with a configuration file: the harness
/// options plus `--config FILE`.
#[derive(Debug, Clone, clap::Args)]
pub struct ProcessArgs {
    /// Harness options.
    #[command(flatten)]
    pub node: NodeArgs,
    /// Parameters (TOML; see config/README.md). Defaults when omitted.
    #[arg(long)]
    pub config: Option<std::path::PathBuf>,
}
