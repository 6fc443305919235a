//! Command line of `pico-sim`.

use pico_harness::NodeArgs;
use pico_sim::io::SimOptions;
use std::path::PathBuf;
use std::time::Duration;

/// The robot in a box: PICO's base, laser range finder and odometry in a
/// simulated world, and a referee that judges the run.
#[derive(Debug, clap::Parser)]
#[command(name = "pico-sim", version)]
pub struct Cli {
    #[command(flatten)]
    pub node: NodeArgs,
    /// The scenario file (TOML).
    #[arg(long)]
    scenario: PathBuf,
    /// Overrides the scenario's seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Overrides the scenario's point map (what a generated hospital is
    /// drawn on).
    #[arg(long)]
    pointmap: Option<PathBuf>,
    /// Overrides the scenario's cabinet order.
    #[arg(long, num_args = 1..)]
    cabinets: Option<Vec<u32>>,
    /// Write the run report (JSON) here.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Write the SVG picture of the run here.
    #[arg(long)]
    picture: Option<PathBuf>,
    /// Write the ground truth of every tick here (JSON lines).
    #[arg(long)]
    trace: Option<PathBuf>,
    /// Lockstep: wait this long for a tick's command before going on without it.
    #[arg(long, default_value_t = 5000)]
    late_timeout_ms: u64,
    /// Lockstep: wait this long for the first command while the set starts.
    #[arg(long, default_value_t = 60_000)]
    startup_timeout_ms: u64,
    /// Lockstep: never run more than a few ticks ahead of the run's recorder
    /// (`pico tap record --hold-lockstep`), so that it loses nothing; a
    /// recorder silent for the late timeout is no longer waited for.
    #[arg(long)]
    await_recorder: bool,
}

impl Cli {
    /// The simulator options.
    pub fn options(&self) -> SimOptions {
        SimOptions {
            scenario: self.scenario.clone(),
            seed: self.seed,
            pointmap: self.pointmap.clone(),
            cabinets: self.cabinets.clone(),
            report: self.report.clone(),
            picture: self.picture.clone(),
            trace: self.trace.clone(),
            late_timeout: Duration::from_millis(self.late_timeout_ms),
            startup_timeout: Duration::from_millis(self.startup_timeout_ms),
            await_recorder: self.await_recorder,
        }
    }
}
