//! The supervisor of one running set: what it knows and one method per
//! concern — heartbeats, the set's start, exits and restarts, a restarted
//! base, hangs, the no-stall rule, swaps, chaos, the mission's messages and
//! control requests. [`Supervisor::wake`] runs them in that order at every
//! wake-up of the supervisor's node.

mod control;
mod suspend;
mod swaps;
mod watch;

use crate::chaos::Chaos;
use crate::policy::{self, Exit, Intensity, SilenceWatch, StandstillWatch};
use crate::set::{Supervision, WorkerSpec};
use crate::supervise::{Launch, Outcome, StopCause, SuperviseError, worker_command, worker_path};
use crate::swap::{PoseView, Swapping};
use crate::workers::{Phase, Worker, describe, send, stop_all, stop_where};
use iceoryx2::prelude::*;
use pico_harness::{Flow, Node, Publisher, Subscriber};
use pico_ipc_types::topics::roles;
use pico_ipc_types::{
    CONTROL_SERVICE, ControlReply, ControlRequest, Header, Heartbeat, MissionState, Odometry, Pose,
    RefereeEvent, SupervisorAlert, topics,
};
use pico_world::report::{ChaosAction, SwapAttempt};
use std::path::PathBuf;
use std::process::{Child, Command};
use std::time::{Duration, Instant};

/// A worker that handled no new tick for this long while the base goes on has stale outputs.
const STALE_AFTER: Duration = Duration::from_secs(1);
/// How often the supervisor looks at the set when nothing wakes it.
const PERIOD: Duration = Duration::from_millis(50);
/// How often at most a wake for inputs also sweeps every concern: a lockstep
/// run wakes the supervisor every tick, thousands of times a second.
const SWEEP: Duration = Duration::from_millis(10);
/// How often the supervisor looks for a starting worker's first heartbeat.
const START_POLL: Duration = Duration::from_millis(1);

/// A control request whose reply waits for a swap.
type Pending =
    iceoryx2::active_request::ActiveRequest<ipc::Service, ControlRequest, (), ControlReply, ()>;
type ControlServer =
    iceoryx2::port::server::Server<ipc::Service, ControlRequest, (), ControlReply, ()>;

/// What happened, as log lines for the report.
#[derive(Debug, Default)]
struct Logs {
    alerts: Vec<String>,
    swap_attempts: Vec<SwapAttempt>,
    chaos: Vec<ChaosAction>,
    observers_failed: Vec<String>,
}

/// The ports the supervisor listens and speaks on.
struct Ports {
    beats: Subscriber<Heartbeat>,
    odometry: Subscriber<Odometry>,
    poses: Subscriber<Pose>,
    says: Subscriber<MissionState>,
    calls: Option<Subscriber<RefereeEvent>>,
    alerts: Publisher<SupervisorAlert>,
    server: ControlServer,
}

/// One running set's supervisor.
pub(crate) struct Supervisor<'a> {
    launch: &'a Launch,
    sup: &'a Supervision,
    ready_timeout: Duration,
    workers: Vec<Worker>,
    ports: Ports,
    view: PoseView,
    swapping: Option<Swapping<Pending>>,
    retiring: Vec<(Child, Instant)>,
    swap_at: Option<(u64, String)>,
    chaos: Option<Chaos>,
    /// Cabinets the mission announced, so that a restarted mission goes on.
    arrived: Vec<u32>,
    next_to_start: usize,
    announced_up: bool,
    watch: StandstillWatch,
    silence: SilenceWatch,
    last_header: Header,
    /// Sim time of the runs before the base's last restart (chaos counts the
    /// whole run's time).
    sim_offset_s: f64,
    base_tick: u64,
    /// When a wake for inputs sweeps every concern again.
    next_sweep: Instant,
    cause: Option<StopCause>,
    logs: Logs,
    /// Ctrl-Z asked the set to stop (real time only).
    suspend: Option<suspend::SuspendRequest>,
}

impl<'a> Supervisor<'a> {
    /// The supervisor of `launch`, its ports on `node`; nothing started yet.
    pub(crate) fn new(launch: &'a Launch, node: &mut Node) -> Result<Self, SuperviseError> {
        let sup = &launch.set.supervision;
        let control = |e: String| SuperviseError::Control(e);
        let name = ServiceName::new(CONTROL_SERVICE).map_err(|e| control(format!("{e:?}")))?;
        let server = node
            .raw()
            .service_builder(&name)
            .request_response::<ControlRequest, ControlReply>()
            .open_or_create()
            .map_err(|e| control(format!("{e:?}")))?
            .server_builder()
            .create()
            .map_err(|e| control(format!("{e:?}")))?;
        let ports = Ports {
            beats: node.subscribe(&topics::HEARTBEAT)?,
            // A tap's deep queue: the no-stall watch sees every odometry
            // sample of a fast lockstep run even when the supervisor lags (its
            // alerts are then the same in every run, as drive's judgement is).
            odometry: node.subscribe_with_buffer(&topics::ODOMETRY, topics::TAP_BUFFER)?,
            // Read on the odometry's wake-ups (every tick) and the sweeps.
            poses: node.subscribe_quiet(&topics::POSE)?,
            says: node.subscribe_quiet(&topics::MISSION_STATE)?,
            calls: if launch.print_mission {
                Some(node.subscribe(&topics::REFEREE)?)
            } else {
                None
            },
            alerts: node.publisher(&topics::ALERT)?,
            server,
        };
        #[allow(clippy::disallowed_methods)] // the supervisor owns wall-clock supervision
        let now0 = Instant::now();
        // The base starts last, once every worker is up, and stops first: its
        // first tick then reaches every stage as it is published, instead of
        // from the history a late subscriber gets on the next heartbeat. (The
        // others start together: none publishes before the base's first tick.)
        let (others, base): (Vec<_>, Vec<_>) = launch.set.workers.iter().partition(|w| !w.base);
        let workers = others
            .into_iter()
            .chain(base)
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
                injected: false,
                intensity: Intensity::new(
                    sup.intensity,
                    Duration::from_secs_f64(sup.intensity_period_s),
                ),
            })
            .collect();
        Ok(Self {
            launch,
            sup,
            ready_timeout: Duration::from_millis(sup.ready_timeout_ms),
            workers,
            ports,
            view: PoseView::default(),
            swapping: None,
            retiring: Vec::new(),
            swap_at: launch.swap_at.clone(),
            chaos: launch.chaos.clone(),
            arrived: Vec::new(),
            next_to_start: 0,
            announced_up: false,
            watch: StandstillWatch::new(sup.standstill_warn_s, sup.standstill_escalate_s),
            silence: SilenceWatch::new(
                Duration::from_secs_f64(sup.standstill_warn_s),
                Duration::from_secs_f64(sup.standstill_escalate_s),
            ),
            last_header: Header::default(),
            sim_offset_s: 0.0,
            base_tick: 0,
            next_sweep: now0,
            cause: None,
            logs: Logs::default(),
            suspend: if launch.clock == pico_harness::ClockMode::Realtime {
                Some(suspend::SuspendRequest::install().map_err(SuperviseError::Signals)?)
            } else {
                None
            },
        })
    }

    /// One look at the set at `now`. A wake for inputs alone (the base's
    /// odometry, every tick) takes in the samples; every concern in turn (the
    /// sweep) runs on the watch period, at most every [`SWEEP`], and whenever
    /// `full` (a child exited, or the period ran out).
    pub(crate) fn wake(&mut self, now: Instant, full: bool) -> Result<Flow, SuperviseError> {
        if !full && now < self.next_sweep {
            self.odometry(now)?;
            self.take_poses()?;
            self.mission_messages()?;
            return Ok(Flow::WaitAtMost(self.next_sweep - now));
        }
        self.next_sweep = now + SWEEP;
        self.suspend_if_asked();
        self.heartbeats(now)?;
        self.start_set(now);
        if self.cause.is_none() {
            self.exits(now);
        }
        if self.cause.is_some() {
            return Ok(Flow::Stop);
        }
        self.hangs(now);
        self.due_restarts(now);
        self.odometry(now)?;
        self.odometry_silence(now)?;
        self.take_poses()?;
        self.scheduled_swap(now);
        self.swap_progress(now);
        self.retire(now);
        self.mission_messages()?;
        self.control_requests(now);
        if self.cause.is_some() {
            return Ok(Flow::Stop);
        }
        // Wake for the next due restart, else on the watch period.
        let next_restart = self
            .workers
            .iter()
            .filter_map(|w| match (&w.child, &w.phase) {
                (None, Phase::Waiting(at)) => Some(at.saturating_duration_since(now)),
                _ => None,
            })
            .min();
        // While the set starts, look for the workers' first heartbeats often:
        // heartbeats wake no one, and the base waits for every other worker.
        let period = if self.starting() { START_POLL } else { PERIOD };
        Ok(Flow::WaitAtMost(
            next_restart.map_or(period, |d| d.min(period)),
        ))
    }

    fn take_poses(&mut self) -> Result<(), SuperviseError> {
        while let Some(p) = self.ports.poses.receive()? {
            self.view.observe(&p);
        }
        Ok(())
    }

    /// Stops what still runs and says what happened; `stopped` is why the
    /// node's loop ended when no concern set a cause.
    pub(crate) fn finish(mut self, stopped: pico_harness::StopReason) -> Outcome {
        let cause = self.cause.take().unwrap_or(match stopped {
            pico_harness::StopReason::Finished => StopCause::StopRequested,
            _ => StopCause::Signal,
        });
        if let Some(mut sw) = self.swapping.take() {
            let _ = sw.child.kill();
            let _ = sw.child.wait();
        }
        for (mut child, _) in self.retiring.drain(..) {
            let _ = child.kill();
            let _ = child.wait();
        }
        stop_all(&mut self.workers);
        Outcome {
            cause,
            restarts: self
                .workers
                .iter()
                .map(|w| (w.spec.name.clone(), w.restarts))
                .collect(),
            alerts: self.logs.alerts,
            swap_attempts: self.logs.swap_attempts,
            chaos: self.logs.chaos,
            observers_failed: self.logs.observers_failed,
        }
    }

    /// The command for a worker, as `start_swap` and chaos need it.
    fn command(&self) -> impl Fn(&WorkerSpec, &PathBuf, &[String]) -> Command + 'a {
        let launch = self.launch;
        move |spec, path, args| worker_command(launch, spec, path, args)
    }

    /// Logs `text` at tick `base_tick` into the alert log (and the terminal of `pico run`).
    fn note(&mut self, text: &str, print: bool) {
        self.logs
            .alerts
            .push(format!("tick {}: {text}", self.base_tick));
        if print && self.launch.print_mission {
            crate::say!("[supervisor] {text}");
        }
    }

    /// Heartbeats: the newest per worker, from its current process only.
    fn heartbeats(&mut self, now: Instant) -> Result<(), SuperviseError> {
        while let Some(hb) = self.ports.beats.receive()? {
            let Some(w) = self
                .workers
                .iter_mut()
                .find(|w| w.spec.name == hb.name.as_str() && w.pid() == Some(hb.header.pid))
            else {
                continue;
            };
            if let Some((t, prev)) = w.beat {
                let dt = now.saturating_duration_since(t).as_secs_f64();
                if dt > 0.0 {
                    w.rate = hb.published.saturating_sub(prev.published) as f64 / dt;
                }
            }
            if w.progress.is_none_or(|(_, steps)| hb.steps > steps) {
                w.progress = Some((now, hb.steps));
            }
            w.beat = Some((now, *hb));
        }
        Ok(())
    }

    /// Whether a worker of the set is still to start (or to send its first heartbeat).
    fn starting(&self) -> bool {
        self.next_to_start < self.workers.len()
    }

    /// Starts the set: every worker but the base at once, then the base,
    /// once all of them have sent their first heartbeat.
    fn start_set(&mut self, now: Instant) {
        loop {
            for i in self.next_to_start..self.workers.len() {
                let w = &mut self.workers[i];
                if w.child.is_some() || (w.spec.base && i > self.next_to_start) {
                    continue;
                }
                // A worker that failed while the set starts waits out its backoff.
                if let Phase::Waiting(at) = w.phase
                    && now < at
                {
                    continue;
                }
                if let Err(e) = spawn(self.launch, w, now) {
                    self.cause = Some(StopCause::StartFailed(e));
                    return;
                }
            }
            let before = self.next_to_start;
            while self
                .workers
                .get(self.next_to_start)
                .is_some_and(|w| w.beat.is_some())
            {
                self.next_to_start += 1;
            }
            // Only the base waits for the others: once they are up, start it now.
            if self.next_to_start == before || !self.starting() {
                break;
            }
        }
        let late = self.workers[self.next_to_start..].iter().find(|w| {
            w.child.is_some()
                && w.beat.is_none()
                && now.saturating_duration_since(w.started) > self.ready_timeout
        });
        if let Some(w) = late {
            self.cause = Some(StopCause::StartFailed(format!(
                "`{}` sent no heartbeat within {} ms",
                w.spec.name, self.sup.ready_timeout_ms
            )));
        }
        if !self.starting() && !self.announced_up {
            self.announced_up = true;
            tracing::info!(set = %self.launch.set.name, instance = %self.launch.instance, workers = self.workers.len(), "the set is up");
        }
    }

    /// Exits (SIGCHLD wakes the loop): the run's end, a refusal, a restart
    /// with backoff, or the end of restarting; a restarted base restarts
    /// the set.
    fn exits(&mut self, now: Instant) {
        let sup = self.sup;
        let mut base_restart: Option<String> = None;
        for w in self.workers.iter_mut() {
            let Some(child) = w.child.as_mut() else {
                continue;
            };
            let Ok(Some(status)) = child.try_wait() else {
                continue;
            };
            w.child = None;
            let (exit, how) = describe(status);
            let name = &w.spec.name;
            if w.spec.base && exit == Exit::Normal {
                tracing::info!(worker = %name, "the base ended the run");
                self.cause = Some(StopCause::BaseFinished);
                return;
            }
            if exit == Exit::BadInput && w.spec.base {
                self.cause = Some(StopCause::BaseFailed(format!("the base `{name}` {how}")));
                return;
            }
            if exit == Exit::BadInput && !w.spec.observer {
                let msg = format!("`{name}` {how}; the set cannot run without it");
                tracing::error!("{msg}");
                self.cause = Some(StopCause::StartFailed(msg));
                return;
            }
            if !policy::restarts(w.spec.restart, exit) {
                tracing::warn!(worker = %name, "{how}; not restarted ({:?})", w.spec.restart);
                if w.spec.observer && exit != Exit::Normal {
                    self.logs.observers_failed.push(format!("`{name}` {how}"));
                }
                if w.spec.base {
                    self.cause = Some(StopCause::BaseFailed(format!("the base `{name}` {how}")));
                    return;
                }
                continue;
            }
            // A fault chaos injected is no sign that restarting does not
            // help (in lockstep, chaos every 20 s of sim time is many kills
            // a wall-clock second).
            let injected = std::mem::take(&mut w.injected);
            if !injected && !w.intensity.record(now) {
                let msg = format!(
                    "`{name}` {how} and was restarted more than {} times within {} s: restarting does not help, stopping the set",
                    sup.intensity, sup.intensity_period_s
                );
                tracing::error!("{msg}");
                self.cause = Some(StopCause::Intensity(msg));
                return;
            }
            let delay = policy::backoff(
                Duration::from_millis(sup.backoff_initial_ms),
                Duration::from_millis(sup.backoff_max_ms),
                w.intensity.in_window().saturating_sub(1),
            );
            w.phase = Phase::Waiting(now + delay);
            w.restarts += 1;
            if w.spec.base && self.launch.set.robot {
                // A robot's world does not start again with its bridge: the
                // rest of the set keeps its pose, its mission and its ticks.
                tracing::warn!(worker = %name, ?delay, "{how}; restarting the bridge alone: the rest of the robot set keeps running");
            } else if w.spec.base {
                tracing::warn!(worker = %name, ?delay, "{how}; restarting");
                base_restart = Some(format!("the base `{name}` {how}"));
            } else {
                tracing::warn!(worker = %name, ?delay, "{how}; restarting");
            }
        }
        if let Some(why) = base_restart {
            self.restart_set(&why, now);
        }
    }

    /// A restarted base starts its world, and its ticks, afresh: every
    /// worker that keeps the base's ticks starts afresh too, the base again last.
    fn restart_set(&mut self, why: &str, now: Instant) {
        let text =
            format!("{why}: restarting the whole set, since every worker follows the base's ticks");
        tracing::warn!(tick = self.base_tick, "{text}");
        self.note(&text, true);
        stop_where(&mut self.workers, |w| !w.spec.base && !w.spec.observer);
        for w in self.workers.iter_mut().filter(|w| !w.spec.observer) {
            if !w.spec.base {
                w.phase = Phase::Waiting(now);
            }
            w.beat = None;
            w.progress = None;
            w.seed_args = None;
        }
        if let Some(mut sw) = self.swapping.take() {
            let _ = sw.child.kill();
            let _ = sw.child.wait();
            if let Some(req) = sw.reply_to.take() {
                let _ = req.send_copy(ControlReply::new(
                    false,
                    "the base restarted, and the set with it: the swap was called off",
                ));
            }
        }
        self.next_to_start = 0;
        self.announced_up = false;
        self.watch =
            StandstillWatch::new(self.sup.standstill_warn_s, self.sup.standstill_escalate_s);
        self.silence.restart(now);
        self.sim_offset_s += self.last_header.stamp_s();
        self.last_header = Header::default();
        self.base_tick = 0;
        self.view = PoseView::default();
        self.arrived.clear();
    }

    /// Hangs: a stale heartbeat means kill (the restart follows the exit).
    fn hangs(&mut self, now: Instant) {
        for w in self.workers.iter_mut() {
            let (Some(pid), Phase::Running) = (w.pid(), &w.phase) else {
                continue;
            };
            let deadline = self.launch.set.heartbeat_timeout(&w.spec);
            let last = w.beat.map_or(w.started, |b| b.0);
            let limit = if w.beat.is_some() {
                deadline
            } else {
                self.ready_timeout
            };
            if policy::hangs(last, now, limit) {
                tracing::warn!(worker = %w.spec.name, pid, "no heartbeat for {:?}: the worker hangs; killing it", now.saturating_duration_since(last));
                send(libc::SIGKILL, pid);
                w.beat = None;
                w.started = now;
            }
        }
    }

    /// Restarts that are due; a localiser restarts from the pose, a mission
    /// from the cabinets already announced.
    fn due_restarts(&mut self, now: Instant) {
        if !self.announced_up {
            return;
        }
        for w in self.workers.iter_mut() {
            if let (None, Phase::Waiting(at)) = (&w.child, &w.phase)
                && now >= *at
            {
                w.seed_args = if w.spec.base && self.launch.set.robot {
                    Some(resume_args(&w.spec.args, self.last_header))
                } else {
                    restart_args(&w.spec, &self.view, &self.arrived)
                };
                if let Err(e) = spawn(self.launch, w, now) {
                    tracing::error!("{e}");
                    w.phase = Phase::Waiting(now + Duration::from_millis(self.sup.backoff_max_ms));
                }
            }
        }
    }
}

/// Starts `w` (with its arguments for this start, if any).
fn spawn(launch: &Launch, w: &mut Worker, now: Instant) -> Result<(), String> {
    let args = w.seed_args.take().unwrap_or_else(|| w.spec.args.clone());
    let child = worker_command(launch, &w.spec, &w.path, &args)
        .spawn()
        .map_err(|e| format!("cannot start `{}` ({}): {e}", w.spec.name, w.path.display()))?;
    tracing::debug!(worker = %w.spec.name, pid = child.id(), "started");
    w.child = Some(child);
    w.phase = Phase::Running;
    w.started = now;
    w.beat = None;
    w.injected = false;
    Ok(())
}

/// A restarted bridge's arguments: its ticks and their time go on from the
/// last odometry the set had (one nominal 30 Hz tick later), so that every
/// worker still running sees them move on.
fn resume_args(args: &[String], last: Header) -> Vec<String> {
    let mut args = args.to_vec();
    args.extend([
        "--from-tick".into(),
        (last.tick + 1).to_string(),
        "--from-ns".into(),
        (last.stamp_ns + 1_000_000_000 / 30).to_string(),
    ]);
    args
}

/// The arguments a restarted worker starts with when they differ from its
/// own: the localiser seeded with the newest tracked pose, the mission told
/// which cabinets it has announced.
fn restart_args(spec: &WorkerSpec, view: &PoseView, arrived: &[u32]) -> Option<Vec<String>> {
    let role = spec.role();
    if role == Some(roles::LOCALISER) && view.tracking.is_some() {
        return Some(view.seeded_args(&spec.args));
    }
    // The mission's restarts get `--visited` with the cabinets announced.
    if role == Some(roles::MISSION) && !arrived.is_empty() {
        let mut args = spec.args.clone();
        args.push("--visited".into());
        args.extend(arrived.iter().map(u32::to_string));
        return Some(args);
    }
    None
}
