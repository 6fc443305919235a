//! The simulator as a process: the harness loop around [`Sim`].

use crate::clock::{Pacing, SimClock};
use crate::report::Report;
use crate::{Sim, SimError};
use pico_harness::{HarnessError, Node, NodeArgs};
use pico_ipc_types::topics;
use pico_world::{Scenario, WorldError};
use std::path::PathBuf;
use std::time::Duration;

/// How to run the simulator.
#[derive(Debug, Clone)]
pub struct SimOptions {
    /// The scenario file.
    pub scenario: PathBuf,
    /// Overrides the scenario's seed.
    pub seed: Option<u64>,
    /// Overrides the scenario's point map.
    pub pointmap: Option<PathBuf>,
    /// Overrides the scenario's cabinet order.
    pub cabinets: Option<Vec<u32>>,
    /// Where to write the report JSON.
    pub report: Option<PathBuf>,
    /// Where to write the SVG picture.
    pub picture: Option<PathBuf>,
    /// Where to write the ground-truth trace (JSON lines).
    pub trace: Option<PathBuf>,
    /// Lockstep: how long to wait for a tick's command before going on without it.
    pub late_timeout: Duration,
    /// Lockstep: how long to wait for the very first command (the set starting up).
    pub startup_timeout: Duration,
    /// Lockstep: stay within [`topics::RECORDER_LAG_TICKS`] of the run's
    /// recorder.
    pub await_recorder: bool,
}

/// Why the simulator stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum SimRunError {
    /// The scenario or its map is unusable (bad input: exit status 2).
    #[error(transparent)]
    World(#[from] WorldError),
    /// The scenario cannot be simulated as asked (bad input: exit status 2).
    #[error(transparent)]
    Sim(#[from] SimError),
    /// Shared memory failed.
    #[error(transparent)]
    Harness(#[from] HarnessError),
    /// An output file could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Output {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}

impl SimRunError {
    /// Whether the error is final (exit status 2, never restarted): the
    /// user's input, or an output file that cannot be written (a restart
    /// would only run the whole scenario again to fail the same way).
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            SimRunError::World(_) | SimRunError::Sim(_) | SimRunError::Output { .. }
        )
    }
}

/// Runs the simulator until the referee ends the run or the process is
/// stopped; writes the report, picture and trace; returns the report.
#[allow(clippy::too_many_lines)]
pub fn run(args: &NodeArgs, opts: &SimOptions) -> Result<Report, SimRunError> {
    let scenario =
        Scenario::load_with_pointmap(&opts.scenario, opts.seed, opts.pointmap.as_deref())?;
    let sim = Sim::new(scenario, opts.cabinets.clone())?;
    let mut node = Node::new(args, topics::roles::SIM)?;
    node.spin_in_lockstep();
    let trace = match &opts.trace {
        Some(path) => {
            let f = std::fs::File::create(path).map_err(|source| SimRunError::Output {
                path: path.clone(),
                source,
            })?;
            Some((path.clone(), std::io::BufWriter::new(f)))
        }
        None => None,
    };
    let pacing = Pacing {
        late_timeout: opts.late_timeout,
        startup_timeout: opts.startup_timeout,
        await_recorder: opts.await_recorder,
    };
    let mut clock = SimClock::new(&mut node, sim, pacing, trace)?;
    let sim = clock.sim();
    tracing::info!(scenario = %sim.scenario().name, seed = sim.scenario().seed, clock = ?node.clock(), start = ?sim.pose(), "simulation starts");
    // Wall time comes only from the harness's wakes: it paces real time and
    // bounds lockstep waits, and never enters the simulation itself.
    let reason = node.run(|wake| clock.on_wake(wake.now))?;
    let (sim, report) = clock.finish(reason)?;
    write_outputs(opts, &sim, &report)?;
    tracing::info!(outcome = %report.outcome, reason = %report.reason, ticks = report.ticks, bumps = report.bumps, "run ended");
    Ok(report)
}

fn write_outputs(opts: &SimOptions, sim: &Sim, report: &Report) -> Result<(), SimRunError> {
    let write = |path: &PathBuf, text: &str| {
        std::fs::write(path, text).map_err(|source| SimRunError::Output {
            path: path.clone(),
            source,
        })
    };
    if let Some(path) = &opts.report {
        let json = serde_json::to_string_pretty(report).map_err(|e| SimRunError::Output {
            path: path.clone(),
            source: e.into(),
        })?;
        write(path, &(json + "\n"))?;
    }
    if let Some(path) = &opts.picture {
        write(path, &sim.picture())?;
    }
    Ok(())
}
