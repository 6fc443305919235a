//! The supervising loop: start the set, watch it, restart, stop it cleanly.

use crate::chaos::inject;
use crate::policy::{self, Exit, Intensity, SilenceWatch, Stall, StandstillWatch};
use crate::set::{LOCALISER_WORKER, ProcessSet, WorkerSpec};
use crate::swap::{PoseView, SwapState, Swapping, start_swap};
use crate::workers::{
    Phase, STOP_GRACE, Worker, describe, send, status_table, stop_all, stop_where,
};
use iceoryx2::prelude::*;
use pico_harness::{ClockMode, Flow, HarnessError, Node, NodeArgs, Publisher};
use pico_ipc_types::{
    AlertKind, CONTROL_SERVICE, ControlKind, ControlReply, ControlRequest, SupervisorAlert, Text,
    topics,
};
use std::collections::BTreeMap;
use std::os::unix::process::CommandExt;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The node name of a supervisor; clients find running sets by it.
pub const SUPERVISOR_NODE: &str = "pico-supervisor";
/// A worker that handled no new tick for this long while the base goes on has stale outputs.
const STALE_AFTER: Duration = Duration::from_secs(1);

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
    /// Hot swaps done or rolled back, as log lines.
    pub swaps: Vec<String>,
    /// Faults injected, as log lines.
    pub chaos: Vec<String>,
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

#[allow(clippy::too_many_lines)]
fn supervise_locked(
    launch: &Launch,
    instance: &pico_harness::Instance,
) -> Result<Outcome, SuperviseError> {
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
    };
    // Before the node: a tap that finds the supervisor finds the note too.
    launch.about.write(instance);
    let mut node = Node::new(&args, topics::roles::SUPERVISOR)?;
    let mut beats = node.subscribe(&topics::HEARTBEAT)?;
    // A tap's deep queue: the no-stall watch sees every odometry sample of a
    // fast lockstep run even when the supervisor lags (its alerts are then
    // the same in every run, as drive's judgement is).
    let mut odometry = node.subscribe_with_buffer(&topics::ODOMETRY, topics::TAP_BUFFER)?;
    let mut poses = node.subscribe(&topics::POSE)?;
    let mut view = PoseView::default();
    let mut swapping: Option<Swapping<Pending>> = None;
    let mut retiring: Vec<(Child, Instant)> = Vec::new();
    let mut swap_log: Vec<String> = Vec::new();
    let mut swap_at = launch.swap_at.clone();
    let mut chaos = launch.chaos.clone();
    let mut chaos_log: Vec<String> = Vec::new();
    // Cabinets the mission announced, so that a restarted mission goes on.
    let mut arrived: Vec<u32> = Vec::new();
    let mut alerts: Publisher<SupervisorAlert> = node.publisher(&topics::ALERT)?;
    let control_name =
        ServiceName::new(CONTROL_SERVICE).map_err(|e| SuperviseError::Control(format!("{e:?}")))?;
    let control = node
        .raw()
        .service_builder(&control_name)
        .request_response::<ControlRequest, ControlReply>()
        .open_or_create()
        .map_err(|e| SuperviseError::Control(format!("{e:?}")))?;
    let server = control
        .server_builder()
        .create()
        .map_err(|e| SuperviseError::Control(format!("{e:?}")))?;

    let mut says = node.subscribe(&topics::MISSION_STATE)?;
    let mut calls = if launch.print_mission {
        Some(node.subscribe(&topics::REFEREE)?)
    } else {
        None
    };
    let sup = &launch.set.supervision;
    #[allow(clippy::disallowed_methods)] // the supervisor owns wall-clock supervision
    let now0 = Instant::now();
    let mut workers: Vec<Worker> = launch
        .set
        .workers
        .iter()
        .map(|spec| Worker {
            path: worker_path(launch, spec),
            spec: spec.clone(),
            child: None,
            phase: Phase::Waiting(now0),
            started: now0,
            beat: None,
            rate: 0.0,
            progress: None,
            restarts: 0,
            seed_args: None,
            intensity: Intensity::new(
                sup.intensity,
                Duration::from_secs_f64(sup.intensity_period_s),
            ),
        })
        .collect();
    let command = |spec: &WorkerSpec, path: &PathBuf, args: &[String]| {
        worker_command(launch, spec, path, args)
    };
    let spawn = |w: &mut Worker, now: Instant| -> Result<(), String> {
        let args = w.seed_args.take().unwrap_or_else(|| w.spec.args.clone());
        let mut cmd = command(&w.spec, &w.path, &args);
        let child = cmd
            .spawn()
            .map_err(|e| format!("cannot start `{}` ({}): {e}", w.spec.name, w.path.display()))?;
        tracing::debug!(worker = %w.spec.name, pid = child.id(), "started");
        w.child = Some(child);
        w.phase = Phase::Running;
        w.started = now;
        w.beat = None;
        Ok(())
    };

    let mut next_to_start = 0usize;
    let mut announced_up = false;
    let mut watch = StandstillWatch::new(sup.standstill_warn_s, sup.standstill_escalate_s);
    let mut silence = SilenceWatch::new(
        Duration::from_secs_f64(sup.standstill_warn_s),
        Duration::from_secs_f64(sup.standstill_escalate_s),
    );
    let mut last_header = pico_ipc_types::Header::default();
    // Sim time of the runs before the base's last restart (chaos counts
    // the whole run's time).
    let mut sim_offset_s = 0.0;
    let mut alert_log: Vec<String> = Vec::new();
    let mut observers_failed: Vec<String> = Vec::new();
    let mut cause: Option<StopCause> = None;
    let mut base_tick = 0u64;
    let ready_timeout = Duration::from_millis(sup.ready_timeout_ms);

    let stop_reason = node.run(|wake| -> Result<Flow, SuperviseError> {
        let now = wake.now;
        // Heartbeats: the newest per worker, from its current process only.
        while let Some(hb) = beats.receive()? {
            if let Some(w) = workers.iter_mut().find(|w| w.spec.name == hb.name.as_str() && w.pid() == Some(hb.header.pid)) {
                if let Some((t, prev)) = w.beat {
                    let dt = now.saturating_duration_since(t).as_secs_f64();
                    if dt > 0.0 {
                        w.rate = hb.published.saturating_sub(prev.published) as f64 / dt;
                    }
                }
                if w.progress.is_none_or(|(_, steps)| hb.steps > steps) {
                    w.progress = Some((now, hb.steps));
                }
                w.beat = Some((now, hb));
            }
        }
        // Start the set in order, each once the one before is ready.
        while next_to_start < workers.len() {
            let w = &mut workers[next_to_start];
            if w.child.is_none() {
                // A worker that failed while the set starts waits out its backoff.
                if let Phase::Waiting(at) = w.phase
                    && now < at
                {
                    break;
                }
                if let Err(e) = spawn(w, now) {
                    cause = Some(StopCause::StartFailed(e));
                    return Ok(Flow::Stop);
                }
            }
            if w.beat.is_some() {
                next_to_start += 1;
                continue;
            }
            if now.saturating_duration_since(w.started) > ready_timeout {
                cause = Some(StopCause::StartFailed(format!("`{}` sent no heartbeat within {} ms", w.spec.name, sup.ready_timeout_ms)));
                return Ok(Flow::Stop);
            }
            break;
        }
        if next_to_start == workers.len() && !announced_up {
            announced_up = true;
            tracing::info!(set = %launch.set.name, instance = %launch.instance, workers = workers.len(), "the set is up");
        }
        // Exits: seen at once (SIGCHLD wakes the loop).
        child_exited.store(false, Ordering::Relaxed);
        let mut base_restart: Option<String> = None;
        for w in workers.iter_mut() {
            let Some(child) = w.child.as_mut() else { continue };
            let Ok(Some(status)) = child.try_wait() else { continue };
            w.child = None;
            let (exit, how) = describe(status);
            if w.spec.base && exit == Exit::Normal {
                tracing::info!(worker = %w.spec.name, "the base ended the run");
                cause = Some(StopCause::BaseFinished);
                return Ok(Flow::Stop);
            }
            if exit == Exit::BadInput && w.spec.base {
                cause = Some(StopCause::BaseFailed(format!("the base `{}` {how}", w.spec.name)));
                return Ok(Flow::Stop);
            }
            if exit == Exit::BadInput && !w.spec.observer {
                let msg = format!("`{}` {how}; the set cannot run without it", w.spec.name);
                tracing::error!("{msg}");
                cause = Some(StopCause::StartFailed(msg));
                return Ok(Flow::Stop);
            }
            if !policy::restarts(w.spec.restart, exit) {
                tracing::warn!(worker = %w.spec.name, "{how}; not restarted ({:?})", w.spec.restart);
                if w.spec.observer && exit != Exit::Normal {
                    observers_failed.push(format!("`{}` {how}", w.spec.name));
                }
                if w.spec.base {
                    cause = Some(StopCause::BaseFailed(format!("the base `{}` {how}", w.spec.name)));
                    return Ok(Flow::Stop);
                }
                continue;
            }
            if !w.intensity.record(now) {
                let msg = format!(
                    "`{}` {how} and was restarted more than {} times within {} s: restarting does not help, stopping the set",
                    w.spec.name, sup.intensity, sup.intensity_period_s
                );
                tracing::error!("{msg}");
                cause = Some(StopCause::Intensity(msg));
                return Ok(Flow::Stop);
            }
            let delay = policy::backoff(Duration::from_millis(sup.backoff_initial_ms), Duration::from_millis(sup.backoff_max_ms), w.intensity.in_window() - 1);
            tracing::warn!(worker = %w.spec.name, ?delay, "{how}; restarting");
            w.phase = Phase::Waiting(now + delay);
            w.restarts += 1;
            if w.spec.base {
                base_restart = Some(format!("the base `{}` {how}", w.spec.name));
            }
        }
        // A restarted base starts its world, and its ticks, afresh: every
        // worker that keeps the base's ticks starts afresh too, in order.
        if let Some(why) = base_restart {
            let text = format!("{why}: restarting the whole set, since every worker follows the base's ticks");
            tracing::warn!(tick = base_tick, "{text}");
            if launch.print_mission {
                println!("[supervisor] {text}");
            }
            alert_log.push(format!("tick {base_tick}: {text}"));
            stop_where(&mut workers, |w| !w.spec.base && !w.spec.observer);
            for w in workers.iter_mut().filter(|w| !w.spec.observer) {
                if !w.spec.base {
                    w.phase = Phase::Waiting(now);
                }
                w.beat = None;
                w.progress = None;
                w.seed_args = None;
            }
            if let Some(mut sw) = swapping.take() {
                let _ = sw.child.kill();
                let _ = sw.child.wait();
                if let Some(req) = sw.reply_to.take() {
                    let _ = req.send_copy(ControlReply::new(false, "the base restarted, and the set with it: the swap was called off"));
                }
            }
            next_to_start = 0;
            announced_up = false;
            watch = StandstillWatch::new(sup.standstill_warn_s, sup.standstill_escalate_s);
            silence.restart(now);
            sim_offset_s += last_header.stamp_s();
            last_header = pico_ipc_types::Header::default();
            base_tick = 0;
            view = PoseView::default();
            arrived.clear();
        }
        // Hangs: a stale heartbeat means kill (the restart follows the exit).
        for w in workers.iter_mut() {
            let (Some(pid), Phase::Running) = (w.pid(), &w.phase) else { continue };
            let deadline = launch.set.heartbeat_timeout(&w.spec);
            let last = w.beat.map_or(w.started, |b| b.0);
            let limit = if w.beat.is_some() { deadline } else { ready_timeout };
            if policy::hangs(last, now, limit) {
                tracing::warn!(worker = %w.spec.name, pid, "no heartbeat for {:?}: the worker hangs; killing it", now.saturating_duration_since(last));
                send(libc::SIGKILL, pid);
                w.beat = None;
                w.started = now;
            }
        }
        // Restarts that are due; a localiser restarts from the pose, a
        // mission from the cabinets already announced.
        for w in workers.iter_mut() {
            if let (None, Phase::Waiting(at)) = (&w.child, &w.phase)
                && now >= *at
                && announced_up
            {
                w.seed_args = restart_args(&w.spec, &view, &arrived);
                if let Err(e) = spawn(w, now) {
                    tracing::error!("{e}");
                    w.phase = Phase::Waiting(now + Duration::from_millis(sup.backoff_max_ms));
                }
            }
        }
        // The no-stall rule, in sim time from the base's odometry.
        while let Some(odo) = odometry.receive()? {
            base_tick = odo.header.tick;
            last_header = odo.header;
            if silence.arrived(now) == Some(Stall::Cleared) && launch.watch_standstill {
                let text = "odometry arrives again".to_owned();
                tracing::info!(tick = base_tick, "{text}");
                alert_log.push(format!("tick {base_tick}: {text}"));
            }
            for kind in chaos.as_mut().map(|c| c.due(sim_offset_s + odo.header.stamp_s())).unwrap_or_default() {
                let text = inject(kind, &mut workers, chaos.as_mut(), &view, &mut swapping, now, &command);
                tracing::warn!(tick = base_tick, "chaos: {text}");
                if launch.print_mission {
                    println!("[supervisor] chaos: {text}");
                }
                chaos_log.push(format!("tick {base_tick}: {text}"));
            }
            let Some(stall) = watch.observe(odo.x_m, odo.y_m, odo.yaw_rad, odo.header.stamp_s()).filter(|_| launch.watch_standstill) else { continue };
            let (kind, text) = match stall {
                Stall::Warn(s) => (AlertKind::Standstill, format!("PICO has stood still for {s:.1} s: recover")),
                Stall::Escalate(s) => (AlertKind::StandstillEscalated, format!("PICO has stood still for {s:.1} s: escalating")),
                Stall::Cleared => (AlertKind::Cleared, "PICO moves again".to_owned()),
            };
            tracing::warn!(tick = base_tick, "{text}");
            alert_log.push(format!("tick {base_tick}: {text}"));
            if let Stall::Escalate(_) = stall {
                // First restart whatever stopped producing; the recovery motion
                // itself is drive's (only drive commands the base).
                for w in workers.iter_mut().filter(|w| !w.spec.base) {
                    // Wall time, not ticks: heartbeats sample the tick every
                    // 100 ms, which in a fast lockstep run is far behind.
                    if let (Some(pid), Some((_, hb)), Some((since, _))) = (w.pid(), w.beat, w.progress)
                        && policy::stale(now.saturating_duration_since(since), hb.steps, STALE_AFTER)
                    {
                        let msg = format!("`{}` published nothing new since tick {}: restarting it", w.spec.name, hb.header.tick);
                        tracing::warn!("{msg}");
                        alert_log.push(format!("tick {base_tick}: {msg}"));
                        send(libc::SIGKILL, pid);
                    }
                }
            }
            let mut alert = SupervisorAlert { kind_raw: kind.raw(), standstill_s: watch.still_for(odo.header.stamp_s()) as f32, text: Text::new(&text), ..Default::default() };
            alert.header = odo.header;
            alerts.publish(alert)?;
        }
        // A base that lives but sends no odometry leaves the robot
        // unwatched: warn, then restart the base (and so the set).
        if announced_up && launch.watch_standstill && let Some(stall) = silence.check(now) {
            let silent = match stall {
                Stall::Warn(s) | Stall::Escalate(s) => s,
                Stall::Cleared => 0.0,
            };
            let text = format!("no odometry from the base for {silent:.1} s");
            tracing::warn!(tick = base_tick, "{text}");
            alert_log.push(format!("tick {base_tick}: {text}"));
            let kind = if let Stall::Escalate(_) = stall {
                if let Some(pid) = workers.iter().find(|w| w.spec.base).and_then(Worker::pid) {
                    let msg = format!("restarting the base (pid {pid}), which restarts the set");
                    tracing::warn!("{msg}");
                    alert_log.push(format!("tick {base_tick}: {msg}"));
                    send(libc::SIGKILL, pid);
                }
                AlertKind::StandstillEscalated
            } else {
                AlertKind::Standstill
            };
            let mut alert = SupervisorAlert { kind_raw: kind.raw(), standstill_s: silent as f32, text: Text::new(&text), ..Default::default() };
            alert.header = last_header;
            alerts.publish(alert)?;
        }
        while let Some(p) = poses.receive()? {
            view.observe(&p);
        }
        // A scheduled swap (`pico run --swap-at`), once the base is there.
        if let Some((tick, variant)) = swap_at.clone()
            && base_tick >= tick
            && view.tracking.is_some()
            && swapping.is_none()
        {
            swap_at = None;
            match start_swap(&workers, &view, &variant, now, &command) {
                Ok(sw) => swapping = Some(sw),
                Err(e) => swap_log.push(format!("tick {base_tick}: swap to {variant} refused: {e}")),
            }
        }
        if let Some(sw) = swapping.as_mut() {
            let state = sw.check(&view, now);
            if state != SwapState::Pending
                && let Some(mut sw) = swapping.take()
            {
                let text = match state {
                    SwapState::Done => {
                        let w = workers.iter_mut().find(|w| w.spec.name == LOCALISER_WORKER);
                        if let Some(w) = w {
                            if let Some(mut old) = w.child.take() {
                                send(libc::SIGTERM, old.id());
                                let _ = old.try_wait();
                                retiring.push((old, now));
                            }
                            w.child = Some(sw.child);
                            w.spec.args = sw.args.clone();
                            w.phase = Phase::Running;
                            w.started = now;
                            w.beat = None;
                            w.progress = None;
                        }
                        format!("tick {base_tick}: swapped the localiser {} → {} (generation {})", sw.from, sw.variant, sw.generation)
                    }
                    SwapState::Failed(why) => {
                        let _ = sw.child.kill();
                        let _ = sw.child.wait();
                        format!("tick {base_tick}: swap {} → {} rolled back: {why}; {} kept", sw.from, sw.variant, sw.from)
                    }
                    SwapState::Pending => String::new(),
                };
                let ok = !text.contains("rolled back");
                if ok { tracing::info!("{text}") } else { tracing::warn!("{text}") }
                if launch.print_mission {
                    println!("[supervisor] {text}");
                }
                swap_log.push(text.clone());
                if let Some(req) = sw.reply_to.take() {
                    let _ = req.send_copy(ControlReply::new(ok, &text));
                }
            }
        }
        // Replaced localisers: reaped, killed after the grace.
        retiring.retain_mut(|(child, since)| match child.try_wait() {
            Ok(Some(_)) => false,
            _ if now.saturating_duration_since(*since) > STOP_GRACE => {
                let _ = child.kill();
                let _ = child.wait();
                false
            }
            _ => true,
        });
        while let Some(m) = says.receive()? {
            if m.event() == Ok(pico_ipc_types::MissionEvent::ArrivedAtCabinet) && !arrived.contains(&m.cabinet) {
                arrived.push(m.cabinet);
            }
            if launch.print_mission {
                crate::print::mission(&m);
            }
        }
        if let Some(calls) = calls.as_mut() {
            while let Some(c) = calls.receive()? {
                crate::print::referee(&c);
            }
        }
        // Control requests.
        while let Ok(Some(request)) = server.receive() {
            let req = *request.payload();
            let reply = match req.kind() {
                Some(ControlKind::Status) => {
                    let mut table = status_table(&launch.set.name, &launch.instance, &workers, now);
                    table.push_str(&format!("localiser: {}\n", view.describe()));
                    if let Some(sw) = &swapping {
                        table.push_str(&format!("swapping to {} (generation {})\n", sw.variant, sw.generation));
                    }
                    ControlReply::new(true, &table)
                }
                Some(ControlKind::Stop) => {
                    cause = Some(StopCause::StopRequested);
                    ControlReply::new(true, "stopping the set")
                }
                Some(ControlKind::Restart) => match workers.iter_mut().find(|w| w.spec.name == req.name.as_str()) {
                    Some(w) => {
                        if let Some(pid) = w.pid() {
                            send(libc::SIGTERM, pid);
                        }
                        ControlReply::new(true, &format!("restarting `{}`", w.spec.name))
                    }
                    None => ControlReply::new(false, &format!("no worker named `{}` in this set", req.name)),
                },
                Some(ControlKind::Swap) => {
                    if swapping.is_some() {
                        ControlReply::new(false, "a swap is already under way")
                    } else if req.name.as_str() != LOCALISER_WORKER {
                        ControlReply::new(false, &format!("only the `{LOCALISER_WORKER}` can be swapped, not `{}`", req.name))
                    } else {
                        match start_swap(&workers, &view, req.variant.as_str(), now, &command) {
                            Ok(mut sw) => {
                                sw.reply_to = Some(request);
                                swapping = Some(sw);
                                continue;
                            }
                            Err(e) => ControlReply::new(false, &e),
                        }
                    }
                }
                None => ControlReply::new(false, "unknown request"),
            };
            let _ = request.send_copy(reply);
        }
        if cause.is_some() {
            return Ok(Flow::Stop);
        }
        // Wake for the next due restart, else on the watch period.
        let next_restart = workers
            .iter()
            .filter_map(|w| match (&w.child, &w.phase) {
                (None, Phase::Waiting(at)) => Some(at.saturating_duration_since(now)),
                _ => None,
            })
            .min();
        let period = Duration::from_millis(50);
        Ok(Flow::WaitAtMost(next_restart.map_or(period, |d| d.min(period))))
    })?;
    let cause = cause.unwrap_or(match stop_reason {
        pico_harness::StopReason::Finished => StopCause::StopRequested,
        _ => StopCause::Signal,
    });
    if let Some(mut sw) = swapping.take() {
        let _ = sw.child.kill();
        let _ = sw.child.wait();
    }
    for (mut child, _) in retiring {
        let _ = child.kill();
        let _ = child.wait();
    }
    stop_all(&mut workers);
    let restarts = workers
        .iter()
        .map(|w| (w.spec.name.clone(), w.restarts))
        .collect();
    Ok(Outcome {
        cause,
        restarts,
        alerts: alert_log,
        swaps: swap_log,
        chaos: chaos_log,
        observers_failed,
    })
}

/// The command that starts worker `spec` (binary `path`, arguments `args`)
/// of `launch`: its instance, name and clock in the environment, its own
/// process group, the base's scenario arguments.
fn worker_command(launch: &Launch, spec: &WorkerSpec, path: &PathBuf, args: &[String]) -> Command {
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
fn worker_path(launch: &Launch, spec: &WorkerSpec) -> PathBuf {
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

/// The worker whose restarts get `--visited` with the cabinets announced.
const MISSION_WORKER: &str = "mission";

/// The arguments a restarted worker starts with when they differ from its
/// own: the localiser seeded with the newest tracked pose, the mission told
/// which cabinets it has announced.
fn restart_args(spec: &WorkerSpec, view: &PoseView, arrived: &[u32]) -> Option<Vec<String>> {
    if spec.name == LOCALISER_WORKER && view.tracking.is_some() {
        return Some(view.seeded_args(&spec.args));
    }
    if spec.name == MISSION_WORKER && !arrived.is_empty() {
        let mut args = spec.args.clone();
        args.push("--visited".into());
        args.extend(arrived.iter().map(u32::to_string));
        return Some(args);
    }
    None
}

/// A control request whose reply waits for a swap.
type Pending =
    iceoryx2::active_request::ActiveRequest<ipc::Service, ControlRequest, (), ControlReply, ()>;
