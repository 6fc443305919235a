//! The workers of a supervised set: their state, signalling them, stopping
//! them all, and the status table.

use crate::policy::{Exit, Intensity};
use crate::set::WorkerSpec;
use pico_ipc_types::Heartbeat;
use std::os::unix::process::ExitStatusExt;
use std::path::PathBuf;
use std::process::{Child, ExitStatus};
use std::time::{Duration, Instant};

/// How long stopping waits for workers to exit after SIGTERM before SIGKILL.
pub(crate) const STOP_GRACE: Duration = Duration::from_secs(2);

/// Whether a worker runs or waits to be (re)started.
pub(crate) enum Phase {
    /// Started (or being started).
    Running,
    /// To be started at this time.
    Waiting(Instant),
}

/// One worker of the set and what the supervisor knows of it.
pub(crate) struct Worker {
    pub(crate) spec: WorkerSpec,
    pub(crate) path: PathBuf,
    pub(crate) child: Option<Child>,
    pub(crate) phase: Phase,
    pub(crate) started: Instant,
    pub(crate) beat: Option<(Instant, Heartbeat)>,
    /// Samples published per second, from the last two heartbeats.
    pub(crate) rate: f64,
    /// When the worker last handled a new tick, and how many it had then.
    pub(crate) progress: Option<(Instant, u64)>,
    pub(crate) restarts: u32,
    pub(crate) intensity: Intensity,
    /// Arguments for the next start only (a localiser restarted with the pose).
    pub(crate) seed_args: Option<Vec<String>>,
    /// Chaos killed or hung this process: its end is the supervisor's doing,
    /// not a failure, and does not count towards the restart intensity.
    pub(crate) injected: bool,
}

impl Worker {
    /// The pid of its current process.
    pub(crate) fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(Child::id)
    }
}

/// An exit status in words, and whether it was normal.
pub(crate) fn describe(status: ExitStatus) -> (Exit, String) {
    match (status.code(), status.signal()) {
        (Some(0), _) => (Exit::Normal, "exited with status 0".into()),
        (Some(2), _) => (
            Exit::BadInput,
            "exited with status 2 (it refused its input or cannot write its output: restarting cannot help)".into(),
        ),
        (Some(c), _) => (Exit::Abnormal, format!("exited with status {c}")),
        (None, Some(s)) => (Exit::Abnormal, format!("was killed by signal {s}")),
        _ => (Exit::Abnormal, "ended".into()),
    }
}

/// Sends `signal` to `pid`.
pub(crate) fn send(signal: i32, pid: u32) {
    // SAFETY: kill(2) with a pid we spawned; no memory is touched.
    unsafe {
        libc::kill(pid as i32, signal);
    }
}

/// Stops every worker: SIGTERM in reverse start order, SIGKILL after the grace.
pub(crate) fn stop_all(workers: &mut [Worker]) {
    stop_where(workers, |_| true);
}

/// Stops the workers `pick` chooses, as [`stop_all`] does.
pub(crate) fn stop_where(workers: &mut [Worker], pick: impl Fn(&Worker) -> bool) {
    for w in workers.iter().rev().filter(|w| pick(w)) {
        if let Some(pid) = w.pid() {
            send(libc::SIGTERM, pid);
        }
    }
    #[allow(clippy::disallowed_methods)] // stopping is bounded by wall time
    let deadline = Instant::now() + STOP_GRACE;
    for w in workers.iter_mut().rev() {
        if !pick(w) {
            continue;
        }
        let Some(child) = w.child.as_mut() else {
            continue;
        };
        loop {
            if let Ok(Some(_)) = child.try_wait() {
                break;
            }
            #[allow(clippy::disallowed_methods)]
            if Instant::now() >= deadline {
                tracing::warn!(worker = %w.spec.name, "did not stop within {STOP_GRACE:?}; killing it");
                let _ = child.kill();
                let _ = child.wait();
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        w.child = None;
    }
}

/// One worker as `pico status` shows it (`--json`: these keys).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub(crate) struct WorkerStatus {
    /// The worker's name.
    pub name: String,
    /// Its process, while it runs.
    pub pid: Option<u32>,
    /// "running", "degraded", "starting", "restarting" or "exited".
    pub state: &'static str,
    /// Restarts so far.
    pub restarts: u32,
    /// How long ago its last heartbeat came, ms.
    pub heartbeat_age_ms: Option<u64>,
    /// The tick of its last heartbeat.
    pub last_tick: Option<u64>,
    /// Samples it has published.
    pub published: Option<u64>,
    /// Its heartbeat rate, Hz.
    pub rate_hz: Option<f64>,
}

/// Every worker's status at `now`.
pub(crate) fn worker_status(workers: &[Worker], now: Instant) -> Vec<WorkerStatus> {
    workers
        .iter()
        .map(|w| {
            let state = match (&w.child, &w.phase, w.beat) {
                (Some(_), _, Some((_, hb))) => match hb.health() {
                    Ok(pico_ipc_types::WorkerHealth::Degraded) => "degraded",
                    _ => "running",
                },
                (Some(_), _, None) => "starting",
                (None, Phase::Waiting(_), _) => "restarting",
                (None, Phase::Running, _) => "exited",
            };
            let beat = w.beat.filter(|_| w.child.is_some());
            WorkerStatus {
                name: w.spec.name.clone(),
                pid: w.pid(),
                state,
                restarts: w.restarts,
                heartbeat_age_ms: beat.map(|(t, _)| {
                    u64::try_from(now.saturating_duration_since(t).as_millis()).unwrap_or(u64::MAX)
                }),
                last_tick: beat.map(|(_, hb)| hb.header.tick),
                published: beat.map(|(_, hb)| hb.published),
                rate_hz: w.beat.is_some().then_some(w.rate),
            }
        })
        .collect()
}

/// The table `pico status` prints.
pub(crate) fn status_table(set: &str, instance: &str, workers: &[WorkerStatus]) -> String {
    use std::fmt::Write as _;
    let mut s = format!("set `{set}` in instance `{instance}`\n");
    let _ = writeln!(
        s,
        "{:<14} {:>8} {:<10} {:>8} {:>12} {:>10} {:>10} {:>9}",
        "worker", "pid", "state", "restarts", "heartbeat", "last tick", "published", "rate/s"
    );
    let or_dash = |v: Option<String>| v.unwrap_or_else(|| "-".into());
    for w in workers {
        let _ = writeln!(
            s,
            "{:<14} {:>8} {:<10} {:>8} {:>12} {:>10} {:>10} {:>9}",
            w.name,
            or_dash(w.pid.map(|p| p.to_string())),
            w.state,
            w.restarts,
            or_dash(w.heartbeat_age_ms.map(|a| format!("{a} ms"))),
            or_dash(w.last_tick.map(|t| t.to_string())),
            or_dash(w.published.map(|p| p.to_string())),
            or_dash(w.rate_hz.map(|r| format!("{r:.1}"))),
        );
    }
    s
}
