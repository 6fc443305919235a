//! Command line of `pico-probe`.

use pico_harness::NodeArgs;
use pico_probe::{Fault, Mode, ProbeConfig};

/// A test worker: publishes scans or listens to them, and misbehaves on request.
#[derive(Debug, clap::Parser)]
#[command(name = "pico-probe", version)]
pub struct Cli {
    #[command(flatten)]
    node: NodeArgs,
    #[command(subcommand)]
    mode: ModeArg,
}

#[derive(Debug, clap::Subcommand)]
enum ModeArg {
    /// Publish raw scans on `sensors/scan`, tick 1, 2, 3, …
    Talk {
        /// Samples per second (wall clock).
        #[arg(long, default_value_t = 100.0)]
        rate_hz: f64,
        /// Stop after this many samples (default: never).
        #[arg(long)]
        count: Option<u64>,
        /// First tick to publish.
        #[arg(long, default_value_t = 1)]
        first_tick: u64,
        /// Abort (crash) when about to publish this tick.
        #[arg(long)]
        crash_at: Option<u64>,
        /// Hang (stop everything, heartbeats included) at this tick.
        #[arg(long)]
        hang_at: Option<u64>,
        /// Stop publishing (but keep heartbeating) at this tick.
        #[arg(long)]
        mute_at: Option<u64>,
    },
    /// Answer every scan on `sensors/scan` with a base command for its tick: a
    /// scripted driver for the simulator in lockstep.
    Drive {
        /// Forward velocity, m/s.
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        vx: f64,
        /// Leftward velocity, m/s.
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        vy: f64,
        /// Rotation rate, rad/s.
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        wz: f64,
        /// From this tick on, command zero velocity.
        #[arg(long)]
        stop_at: Option<u64>,
    },
    /// Publish an idle drive target for every conditioned scan: a mission
    /// that keeps PICO still (for the no-stall rule's test).
    Hold,
    /// Print every scan received on `sensors/scan` as `tick=<t> seq=<s> pid=<p>`.
    Listen {
        /// Stop after this many samples (default: never).
        #[arg(long)]
        count: Option<u64>,
    },
}

impl From<Cli> for ProbeConfig {
    fn from(cli: Cli) -> Self {
        let mode = match cli.mode {
            ModeArg::Talk {
                rate_hz,
                count,
                first_tick,
                crash_at,
                hang_at,
                mute_at,
            } => Mode::Talk {
                rate_hz,
                count,
                first_tick,
                faults: [
                    crash_at.map(Fault::Crash),
                    hang_at.map(Fault::Hang),
                    mute_at.map(Fault::Mute),
                ]
                .into_iter()
                .flatten()
                .collect(),
            },
            ModeArg::Listen { count } => Mode::Listen { count },
            ModeArg::Hold => Mode::Hold,
            ModeArg::Drive {
                vx,
                vy,
                wz,
                stop_at,
            } => Mode::Drive {
                vx,
                vy,
                wz,
                stop_at,
            },
        };
        ProbeConfig {
            node: cli.node,
            mode,
        }
    }
}
