//! The supervising loop: start the set, watch it, restart, stop it cleanly.

use crate::set::{ProcessSet, WorkerSpec};
use crate::supervisor::Supervisor;
use crate::workers::describe;
use iceoryx2::prelude::*;
use pico_harness::{ClockMode, HarnessError, Node, NodeArgs};
use pico_ipc_types::topics;
use pico_world::report::{ChaosAction, SwapAttempt};
use std::collections::BTreeMap;
use std::os::unix::process::CommandExt;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// The node name of a supervisor; clients find running sets by it.
pub const SUPERVISOR_NODE: &str = topics::SUPERVISOR_NAME;

/// What to start and how.
#[derive(Debug, Clone)]
pub struct Launch {
    /// The process set.
    pub set: ProcessSet,
    /// The instance.
    pub instance: String,
    /// Lockstep or real time.
    pub clock: ClockMode,
    /// Where worker binaries are found (beside `pico`).
    pub bin_dir: PathBuf,
    /// Arguments for the base worker (scenario, outputs).
    pub base_args: Vec<String>,
    /// Print what PICO says and what the referee calls on stdout (`pico run`).
    pub print_mission: bool,
    /// Log filter for the workers (`PICO_LOG`), unless the user set one.
    pub worker_log: Option<String>,
    /// Hot-swap the localiser to this variant once the base reaches this tick.
    pub swap_at: Option<(u64, String)>,
    /// Faults to inject (`--chaos`).
    pub chaos: Option<crate::chaos::Chaos>,
    /// The scenario and map, noted for taps (see [`crate::about`]).
    pub about: crate::about::About,
    /// Whether to enforce the no-stall rule (not on a replay, whose base is a
    /// recording that cannot be made to move).
    pub watch_standstill: bool,
    /// The ring's lockstep spin, µs (0: none; `--spin-us`).
    pub spin_us: u64,
}

/// Why the set stopped.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum StopCause {
    /// The base ended the run (`pico run`).
    BaseFinished,
    /// `pico stop`.
    StopRequested,
    /// SIGINT/SIGTERM to the supervisor.
    Signal,
    /// Restarting did not help: more than N restarts in T seconds.
    Intensity(String),
    /// A worker could not be started.
    StartFailed(String),
    /// The base exited abnormally and is not restarted (its restart policy).
    BaseFailed(String),
}

/// What supervision leaves behind.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// Why it stopped.
    pub cause: StopCause,
    /// Restarts per worker.
    pub restarts: BTreeMap<String, u32>,
    /// Alerts raised and escalations carried out, as log lines.
    pub alerts: Vec<String>,
    /// Hot swaps tried: done, rolled back or refused.
    pub swap_attempts: Vec<SwapAttempt>,
    /// Faults injected.
    pub chaos: Vec<ChaosAction>,
    /// Observers (a recorder) that ended abnormally: what they hold is
    /// incomplete.
    pub observers_failed: Vec<String>,
}

/// Why supervision could not run at all.
#[derive(Debug, thiserror::Error)]
pub enum SuperviseError {
    /// Shared memory failed.
    #[error(transparent)]
    Harness(#[from] HarnessError),
    /// A supervisor already runs in this instance.
    #[error(
        "instance `{0}` already has a running supervisor; stop it first (pico stop --instance {0})"
    )]
    AlreadyRunning(String),
    /// The control service could not be created.
    #[error("cannot create the control service: {0}")]
    Control(String),
    /// Signal handlers could not be installed.
    #[error("cannot watch child processes: {0}")]
    Signals(#[source] std::io::Error),
}

/// Whether `instance` has a live supervisor node.
pub fn supervisor_alive(instance: &pico_harness::Instance) -> bool {
    let mut alive = false;
    let _ = iceoryx2::node::Node::<ipc::Service>::list(instance.config(), |state| {
        if let NodeState::Alive(view) = state
            && let Some(d) = iceoryx2::node::NodeView::details(&view)
            && d.name().as_str() == SUPERVISOR_NODE
        {
            alive = true;
        }
        CallbackProgression::Continue
    });
    alive
}

/// Starts the set and supervises it until it stops; returns why.
///
/// The instance is locked for the set's whole life, so a second set can
/// never run in it at the same time, and what the set leaves there is
/// removed before the lock is let go.
pub fn supervise(launch: &Launch) -> Result<Outcome, SuperviseError> {
    let instance = pico_harness::Instance::new(&launch.instance).map_err(HarnessError::from)?;
    let lock = instance.lock().map_err(|e| match e {
        pico_harness::InstanceError::Locked(name) => SuperviseError::AlreadyRunning(name),
        other => SuperviseError::Harness(other.into()),
    })?;
    if supervisor_alive(&instance) {
        return Err(SuperviseError::AlreadyRunning(launch.instance.clone()));
    }
    let outcome = supervise_locked(launch, &instance);
    if let Err(e) = instance.remove_leftovers() {
        tracing::warn!(instance = %launch.instance, "cannot remove what the set left: {e}");
    }
    drop(lock);
    outcome
}

fn supervise_locked(
    launch: &Launch,
    instance: &pico_harness::Instance,
) -> Result<Outcome, SuperviseError> {
    // SIGCHLD wakes the loop, so that exits are seen at once.
    let child_exited = Arc::new(AtomicBool::new(false));
    signal_hook::flag::register(signal_hook::consts::SIGCHLD, Arc::clone(&child_exited))
        .map_err(SuperviseError::Signals)?;
    let args = NodeArgs {
        instance: launch.instance.clone(),
        worker_name: Some(SUPERVISOR_NODE.into()),
        clock: launch.clock,
        heartbeat_ms: 200,
        supervisor_pid: None,
        check: false,
        standstill_warn_s: launch.set.supervision.standstill_warn_s,
        standstill_escalate_s: launch.set.supervision.standstill_escalate_s,
        // Beside the ring, not on it: the supervisor never spins.
        lockstep_spin_us: 0,
    };
    // Before the node: a tap that finds the supervisor finds the note too.
    launch.about.write(instance);
    let mut node = Node::new(&args, topics::roles::SUPERVISOR)?;
    let mut supervisor = Supervisor::new(launch, &mut node)?;
    let stopped = node.run(|wake| {
        let exited = child_exited.swap(false, Ordering::Relaxed);
        supervisor.wake(wake.now, exited || !wake.inputs)
    })?;
    Ok(supervisor.finish(stopped))
}

/// The command that starts worker `spec` (binary `path`, arguments `args`)
/// of `launch`: its instance, name and clock in the environment, its own
/// process group, the base's scenario arguments.
pub(crate) fn worker_command(
    launch: &Launch,
    spec: &WorkerSpec,
    path: &PathBuf,
    args: &[String],
) -> Command {
    let mut cmd = Command::new(path);
    cmd.args(args)
        .env("PICO_INSTANCE", &launch.instance)
        .env("PICO_WORKER", &spec.name)
        .env(
            "PICO_CLOCK",
            match launch.clock {
                ClockMode::Lockstep => "lockstep",
                ClockMode::Realtime => "realtime",
            },
        )
        .env("PICO_SUPERVISOR_PID", std::process::id().to_string())
        .env(
            "PICO_STANDSTILL_WARN_S",
            launch.set.supervision.standstill_warn_s.to_string(),
        )
        .env(
            "PICO_STANDSTILL_ESCALATE_S",
            launch.set.supervision.standstill_escalate_s.to_string(),
        )
        .env("PICO_LOCKSTEP_SPIN_US", launch.spin_us.to_string())
        .stdin(Stdio::null())
        // Its own process group: a Ctrl-C in the terminal reaches only the
        // supervisor, which then stops the workers in order.
        .process_group(0);
    if spec.base {
        cmd.args(&launch.base_args);
    }
    if let Some(filter) = &launch.worker_log
        && std::env::var_os("PICO_LOG").is_none()
    {
        cmd.env("PICO_LOG", filter);
    }
    cmd
}

/// The binary a worker spec starts.
pub(crate) fn worker_path(launch: &Launch, spec: &WorkerSpec) -> PathBuf {
    if spec.binary.contains('/') {
        PathBuf::from(&spec.binary)
    } else {
        launch.bin_dir.join(&spec.binary)
    }
}

/// Checks, before anything starts, that every worker accepts its
/// configuration and input files: each is started with `--check` (all at
/// once), loads what it would load and exits. A worker that refuses (status
/// 2) is named with what it said. Observers and `pico`'s own subcommands
/// (the recorder, a replay's player) check their inputs themselves.
pub fn preflight(launch: &Launch) -> Result<(), String> {
    let mut checks = Vec::new();
    for spec in launch
        .set
        .workers
        .iter()
        .filter(|w| !w.observer && w.binary != "pico")
    {
        let path = worker_path(launch, spec);
        let mut cmd = worker_command(launch, spec, &path, &spec.args);
        cmd.env("PICO_CHECK", "true")
            .env("PICO_LOG", "error")
            .env("NO_COLOR", "1")
            .env_remove("PICO_SUPERVISOR_PID")
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        let child = cmd
            .spawn()
            .map_err(|e| format!("cannot start `{}` ({}): {e}", spec.name, path.display()))?;
        checks.push((spec, child));
    }
    let mut refused = Vec::new();
    for (spec, child) in checks {
        let out = child
            .wait_with_output()
            .map_err(|e| format!("cannot check `{}`: {e}", spec.name))?;
        if out.status.success() {
            continue;
        }
        let said = String::from_utf8_lossy(&out.stderr);
        let said = said
            .lines()
            .filter_map(|l| l.split_once("ERROR").map(|(_, m)| m.trim().to_owned()))
            .next_back()
            .unwrap_or_else(|| said.trim().to_owned());
        let how = match out.status.code() {
            Some(2) => "refused its input".to_owned(),
            _ => describe(out.status).1,
        };
        refused.push(format!("worker `{}` {how}: {said}", spec.name));
    }
    if refused.is_empty() {
        Ok(())
    } else {
        Err(refused.join("\n"))
    }
}
