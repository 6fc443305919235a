//! The simulator's clock: when the next tick goes out. In real time it keeps
//! the 30 Hz grid; in lockstep a tick goes out once the previous tick's
//! command is in (or, after a timeout, without it, counted late), and stays
//! within [`topics::RECORDER_LAG_TICKS`] of the run's recorder when asked.
//!
//! [`SimClock`] is built on any [`Wiring`] (a node or an in-memory bus) and
//! handed the wall clock at each wake, so its pacing is unit-tested without
//! shared memory or real time.

use crate::Sim;
use crate::base::Twist;
use crate::io::SimRunError;
use crate::referee::Call;
use crate::report::{Latency, Report, TraceLine};
use pico_harness::{ClockMode, Flow, Publisher, StopReason, Subscriber, Wiring};
use pico_ipc_types::ring::Read;
use pico_ipc_types::{
    BaseCommand, Header, Heartbeat, MissionState, Odometry, Pose, RawScan, RefereeEvent,
    RefereeKind, SimTruth, Text, topics,
};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// How long a lockstep simulator waits between looks when nothing wakes it.
const POLL: Duration = Duration::from_millis(50);

/// How the clock waits in lockstep.
#[derive(Debug, Clone, Copy)]
pub struct Pacing {
    /// How long to wait for a tick's command before going on without it.
    pub late_timeout: Duration,
    /// How long to wait for the very first command (the set starting up).
    pub startup_timeout: Duration,
    /// Whether to stay within [`topics::RECORDER_LAG_TICKS`] of the recorder.
    pub await_recorder: bool,
}

/// An open ground-truth trace: its path (for errors) and its writer.
pub type Trace = (PathBuf, BufWriter<File>);

/// The run's recorder, as a lockstep simulator waits for it.
struct Recorder {
    progress: Subscriber<Heartbeat>,
    /// The newest tick it has written.
    tick: Option<u64>,
    /// Since when the simulator has been waiting for it without hearing
    /// it get further.
    since: Option<Instant>,
}

enum Hold {
    /// Go on.
    No,
    /// Wait for the recorder.
    Wait,
    /// It has been silent too long: stop waiting for it.
    GiveUp,
}

impl Recorder {
    fn hear(&mut self) -> Result<(), SimRunError> {
        while let Some(p) = self.progress.receive()? {
            if Some(p.header.tick) > self.tick {
                self.tick = Some(p.header.tick);
                self.since = None;
            }
        }
        Ok(())
    }

    /// Whether tick `tick` may go out now.
    fn holds(&mut self, tick: u64, now: Instant, limit: Duration) -> Hold {
        if self
            .tick
            .is_some_and(|t| t + topics::RECORDER_LAG_TICKS >= tick)
        {
            self.since = None;
            return Hold::No;
        }
        let since = *self.since.get_or_insert(now);
        if now.saturating_duration_since(since) >= limit {
            Hold::GiveUp
        } else {
            Hold::Wait
        }
    }
}

struct Outputs {
    scan: Publisher<RawScan>,
    odometry: Publisher<Odometry>,
    truth: Publisher<SimTruth>,
    referee: Publisher<RefereeEvent>,
    trace: Option<Trace>,
}

impl Outputs {
    fn publish_tick(&mut self, sim: &mut Sim) -> Result<(), SimRunError> {
        // The scan, the tick's trigger, last: a stage woken by it finds the
        // tick's odometry already in.
        self.odometry.publish(sim.odometry())?;
        self.truth.publish(sim.truth())?;
        let mut scan = self.scan.loan()?;
        sim.scan(&mut scan);
        scan.send()?;
        if let Some((path, w)) = &mut self.trace {
            let p = sim.pose();
            let people = sim.people();
            let movers = sim.movers();
            let line = TraceLine {
                tick: sim.tick(),
                t_s: sim.tick() as f64 * sim.dt(),
                x_m: p.p.x,
                y_m: p.p.y,
                yaw_rad: p.yaw,
                people: &people,
                movers: &movers,
            };
            serde_json::to_writer(&mut *w, &line)
                .map_err(std::io::Error::from)
                .and_then(|()| w.write_all(b"\n"))
                .map_err(|source| SimRunError::Output {
                    path: path.clone(),
                    source,
                })?;
        }
        Ok(())
    }

    fn publish_calls(&mut self, sim: &Sim, calls: Vec<Call>) -> Result<(), SimRunError> {
        for call in calls {
            let p = sim.pose();
            let (kind, value, text) = match call {
                Call::Bump(b) => (
                    RefereeKind::Bump,
                    b.t_s as f32,
                    format!("bump at ({:.2}, {:.2})", b.x_m, b.y_m),
                ),
                Call::Visited(c) => (
                    RefereeKind::CabinetVisited,
                    c as f32,
                    format!("cabinet {c} visited"),
                ),
                Call::Escaped => (RefereeKind::Escaped, 0.0, "finish line crossed".to_owned()),
                Call::Standstill(s) => (
                    RefereeKind::StandstillViolation,
                    s as f32,
                    format!("stood still {s:.1} s"),
                ),
            };
            tracing::info!(tick = sim.tick(), "referee: {text}");
            self.referee.publish(RefereeEvent {
                header: Header::at(sim.tick(), 0),
                kind_raw: kind.raw(),
                value,
                x_m: p.p.x as f32,
                y_m: p.p.y as f32,
                text: Text::new(&text),
                ..Default::default()
            })?;
        }
        Ok(())
    }
}

/// The simulator's half of the ring: its ports, its pacing and the
/// simulation it advances.
pub struct SimClock {
    sim: Sim,
    clock: ClockMode,
    period: Duration,
    pacing: Pacing,
    commands: Subscriber<BaseCommand>,
    states: Subscriber<MissionState>,
    poses: Subscriber<Pose>,
    recorder: Option<Recorder>,
    out: Outputs,
    /// The first wake and the newest (wall time, for the report only).
    started: Option<Instant>,
    last_wake: Option<Instant>,
    /// When the current tick is due (real time) or went out (lockstep).
    published_at: Option<Instant>,
    /// When the current tick's samples went out, for the scan → command
    /// latency; the newest tick whose latency was taken.
    sent_at: Option<Instant>,
    answered_tick: Option<u64>,
    latencies_us: Vec<f64>,
    /// The newest command and the tick it answers.
    latest: Option<(u64, Twist)>,
    any_command: bool,
}

impl SimClock {
    /// Opens the simulator's ports on `wiring` (declaring how it reads each,
    /// as the ring's spec `sim` says) around `sim`.
    pub fn new<W: Wiring>(
        wiring: &mut W,
        sim: Sim,
        pacing: Pacing,
        trace: Option<Trace>,
    ) -> Result<Self, SimRunError> {
        wiring.declare(topics::BASE_COMMAND.name, Read::Previous)?;
        let commands = wiring.subscribe(&topics::BASE_COMMAND)?;
        // The command wakes it; what the mission said and the pose came before it.
        wiring.declare(topics::MISSION_STATE.name, Read::Queue)?;
        let states = wiring.subscribe_quiet(&topics::MISSION_STATE)?;
        wiring.declare(topics::POSE.name, Read::Queue)?;
        let poses = wiring.subscribe_quiet(&topics::POSE)?;
        let recorder = if pacing.await_recorder {
            wiring.declare(topics::RECORDER_PROGRESS.name, Read::Queue)?;
            Some(Recorder {
                progress: wiring.subscribe(&topics::RECORDER_PROGRESS)?,
                tick: None,
                since: None,
            })
        } else {
            None
        };
        let out = Outputs {
            scan: wiring.publisher(&topics::SCAN)?,
            odometry: wiring.publisher(&topics::ODOMETRY)?,
            truth: wiring.publisher(&topics::TRUTH)?,
            referee: wiring.publisher(&topics::REFEREE)?,
            trace,
        };
        Ok(Self {
            period: Duration::from_secs_f64(sim.dt()),
            sim,
            clock: wiring.clock(),
            pacing,
            commands,
            states,
            poses,
            recorder,
            out,
            started: None,
            last_wake: None,
            published_at: None,
            sent_at: None,
            answered_tick: None,
            latencies_us: Vec::new(),
            latest: None,
            any_command: false,
        })
    }

    /// The simulation.
    pub fn sim(&self) -> &Sim {
        &self.sim
    }

    /// Handles one wake at wall time `now`: takes in what arrived, sends the
    /// next tick when it is due, and says how long to wait.
    pub fn on_wake(&mut self, now: Instant) -> Result<Flow, SimRunError> {
        self.last_wake = Some(now);
        let Some(published) = self.published_at else {
            self.started = Some(now);
            return self.send_tick(now, now);
        };
        self.hear(now)?;
        if self.sim.ended() {
            return Ok(Flow::Stop);
        }
        let due = match self.clock {
            ClockMode::Lockstep => self.lockstep_due(now, published),
            ClockMode::Realtime => {
                let due = published + self.period;
                if now < due { Err(due - now) } else { Ok(()) }
            }
        };
        match due {
            Err(wait) => Ok(Flow::WaitAtMost(wait)),
            Ok(()) => {
                let calls = self.sim.advance(self.latest);
                self.out.publish_calls(&self.sim, calls)?;
                // Keep the 30 Hz grid; resynchronise after a stall longer than a tick.
                let next = match self.clock {
                    ClockMode::Realtime
                        if now.saturating_duration_since(published) < 2 * self.period =>
                    {
                        published + self.period
                    }
                    _ => now,
                };
                let flow = self.send_tick(now, next)?;
                Ok(if self.sim.ended() { Flow::Stop } else { flow })
            }
        }
    }

    /// Publishes the current tick (sent at `now`, counted from `at`).
    fn send_tick(&mut self, now: Instant, at: Instant) -> Result<Flow, SimRunError> {
        self.out.publish_tick(&mut self.sim)?;
        self.sent_at = Some(now);
        self.published_at = Some(at);
        Ok(match self.clock {
            ClockMode::Realtime => {
                Flow::WaitAtMost((at + self.period).saturating_duration_since(now))
            }
            ClockMode::Lockstep => Flow::WaitAtMost(POLL),
        })
    }

    /// Takes in the commands, what the mission said, the poses and the
    /// recorder's progress. Commands first: whatever the mission said and
    /// the localiser estimated for this tick was published before its
    /// command, so it is all in by the time the command is (in lockstep the
    /// same run hears the same things at the same tick, however loaded the
    /// machine is).
    fn hear(&mut self, now: Instant) -> Result<(), SimRunError> {
        while let Some(c) = self.commands.receive()? {
            self.any_command = true;
            if c.header.tick == self.sim.tick()
                && self.answered_tick != Some(c.header.tick)
                && let Some(t0) = self.sent_at
            {
                self.answered_tick = Some(c.header.tick);
                self.latencies_us
                    .push(now.saturating_duration_since(t0).as_secs_f64() * 1e6);
            }
            if self.latest.is_none_or(|(t, _)| c.header.tick >= t) {
                let twist = Twist {
                    vx: c.vx_mps,
                    vy: c.vy_mps,
                    wz: c.wz_radps,
                };
                self.latest = Some((c.header.tick, twist));
            }
        }
        while let Some(msg) = self.states.receive()? {
            let calls = self.sim.announce(&msg);
            self.out.publish_calls(&self.sim, calls)?;
        }
        while let Some(p) = self.poses.receive()? {
            self.sim.pose_heard(&p);
        }
        if let Some(r) = self.recorder.as_mut() {
            r.hear()?;
        }
        Ok(())
    }

    /// In lockstep, whether the next tick may go out (`Ok`) or how long to
    /// wait at most before looking again (`Err`).
    fn lockstep_due(&mut self, now: Instant, published: Instant) -> Result<(), Duration> {
        let answered = self.latest.is_some_and(|(t, _)| t >= self.sim.tick());
        let limit = if self.any_command {
            self.pacing.late_timeout
        } else {
            self.pacing.startup_timeout
        };
        if answered && let Some(r) = self.recorder.as_mut() {
            match r.holds(self.sim.tick(), now, limit) {
                Hold::No => {}
                Hold::Wait => return Err(POLL),
                Hold::GiveUp => {
                    tracing::warn!(
                        tick = self.sim.tick(),
                        recorded = ?r.tick,
                        "the recorder fell behind and stays silent; no longer waiting for it"
                    );
                    self.recorder = None;
                }
            }
        }
        if answered {
            return Ok(());
        }
        let waited = now.saturating_duration_since(published);
        if waited >= limit {
            self.sim.count_late();
            tracing::debug!(tick = self.sim.tick(), "late tick: no command in time");
            Ok(())
        } else {
            // (Late joiners get this tick's samples from the history: the
            // harness delivers it on every heartbeat.)
            Err((limit - waited).min(POLL))
        }
    }

    /// Ends the run (`reason` says why the loop stopped): the report, with
    /// the wall time and the command latencies, and the referee's last word.
    pub fn finish(mut self, reason: StopReason) -> Result<(Sim, Report), SimRunError> {
        if reason != StopReason::Finished {
            self.sim.abort(match reason {
                StopReason::ParentGone => "the supervisor died",
                _ => "stopped by a signal",
            });
        }
        let wall = match (self.started, self.last_wake) {
            (Some(s), Some(e)) => e.saturating_duration_since(s).as_secs_f64(),
            _ => 0.0,
        };
        let mut report = self.sim.report(wall);
        report.command_latency_us = Latency::of(&mut self.latencies_us);
        self.out.referee.publish(RefereeEvent {
            header: Header::at(self.sim.tick(), 0),
            kind_raw: RefereeKind::RunEnded.raw(),
            text: Text::new(&format!("{}: {}", report.outcome, report.reason)),
            ..Default::default()
        })?;
        if let Some((path, mut w)) = self.out.trace.take() {
            w.flush()
                .map_err(|source| SimRunError::Output { path, source })?;
        }
        Ok((self.sim, report))
    }
}

#[cfg(test)]
#[path = "clock_tests.rs"]
mod tests;
