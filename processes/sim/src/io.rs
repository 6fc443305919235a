//! The simulator as a process: the harness loop around [`Sim`].

use crate::base::Twist;
use crate::referee::Call;
use crate::report::{Report, TraceLine};
use crate::{Sim, SimError};
use pico_harness::{ClockMode, Flow, HarnessError, Node, NodeArgs, Publisher, StopReason};
use pico_ipc_types::{RawScan, RefereeEvent, RefereeKind, Text, topics};
use pico_world::{Scenario, WorldError};
use std::io::Write;
use std::path::PathBuf;
use std::time::{Duration, Instant};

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

/// The run's recorder, as a lockstep simulator waits for it.
struct Recorder {
    progress: pico_harness::Subscriber<pico_ipc_types::Heartbeat>,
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

struct Outputs {
    scan: Publisher<RawScan>,
    odometry: Publisher<pico_ipc_types::Odometry>,
    truth: Publisher<pico_ipc_types::SimTruth>,
    referee: Publisher<RefereeEvent>,
    trace: Option<(PathBuf, std::io::BufWriter<std::fs::File>)>,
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
            let mut ev = RefereeEvent {
                kind_raw: kind.raw(),
                value,
                x_m: p.p.x as f32,
                y_m: p.p.y as f32,
                text: Text::new(&text),
                ..Default::default()
            };
            ev.header = pico_ipc_types::Header::at(sim.tick(), 0);
            self.referee.publish(ev)?;
        }
        Ok(())
    }
}

/// Runs the simulator until the referee ends the run or the process is
/// stopped; writes the report, picture and trace; returns the report.
#[allow(clippy::too_many_lines)]
pub fn run(args: &NodeArgs, opts: &SimOptions) -> Result<Report, SimRunError> {
    let scenario =
        Scenario::load_with_pointmap(&opts.scenario, opts.seed, opts.pointmap.as_deref())?;
    let mut sim = Sim::new(scenario, opts.cabinets.clone())?;
    let mut node = Node::new(args, topics::roles::SIM)?;
    node.spin_in_lockstep();
    let mut commands = node.subscribe(&topics::BASE_COMMAND)?;
    // The command wakes it; what the mission said and the pose came before it.
    let mut states = node.subscribe_quiet(&topics::MISSION_STATE)?;
    let mut poses = node.subscribe_quiet(&topics::POSE)?;
    let mut recorder = if opts.await_recorder {
        Some(Recorder {
            progress: node.subscribe(&topics::RECORDER_PROGRESS)?,
            tick: None,
            since: None,
        })
    } else {
        None
    };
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
    let mut out = Outputs {
        scan: node.publisher(&topics::SCAN)?,
        odometry: node.publisher(&topics::ODOMETRY)?,
        truth: node.publisher(&topics::TRUTH)?,
        referee: node.publisher(&topics::REFEREE)?,
        trace,
    };
    let clock = node.clock();
    let period = Duration::from_secs_f64(sim.dt());
    tracing::info!(scenario = %sim.scenario().name, seed = sim.scenario().seed, ?clock, start = ?sim.pose(), "simulation starts");

    // Wall time comes only from the harness's wakes: it paces real time and
    // bounds lockstep waits, and never enters the simulation itself.
    let mut started: Option<Instant> = None;
    let mut last_wake: Option<Instant> = None;
    let mut published_at = None::<Instant>;
    // When the current tick's samples went out, and the scan → command times.
    let mut sent_at = None::<Instant>;
    let mut answered_tick = None::<u64>;
    let mut latencies_us: Vec<f64> = Vec::new();
    let mut latest: Option<(u64, Twist)> = None;
    let mut any_command = false;
    let reason = node.run(|wake| -> Result<Flow, SimRunError> {
        let now = wake.now;
        last_wake = Some(now);
        let Some(published) = published_at else {
            started = Some(now);
            out.publish_tick(&mut sim)?;
            published_at = Some(now);
            sent_at = Some(now);
            return Ok(Flow::WaitAtMost(match clock {
                ClockMode::Realtime => period,
                ClockMode::Lockstep => Duration::from_millis(50),
            }));
        };
        // Commands first: whatever the mission said and the localiser
        // estimated for this tick was published before its command, so it is
        // all in by the time the command is (in lockstep the same run hears the
        // same things at the same tick, however loaded the machine is).
        while let Some(c) = commands.receive()? {
            any_command = true;
            if c.header.tick == sim.tick()
                && answered_tick != Some(c.header.tick)
                && let Some(t0) = sent_at
            {
                answered_tick = Some(c.header.tick);
                latencies_us.push(now.saturating_duration_since(t0).as_secs_f64() * 1e6);
            }
            if latest.is_none_or(|(t, _)| c.header.tick >= t) {
                latest = Some((
                    c.header.tick,
                    Twist {
                        vx: c.vx_mps,
                        vy: c.vy_mps,
                        wz: c.wz_radps,
                    },
                ));
            }
        }
        while let Some(msg) = states.receive()? {
            let calls = sim.announce(&msg);
            out.publish_calls(&sim, calls)?;
        }
        while let Some(p) = poses.receive()? {
            sim.pose_heard(&p);
        }
        if let Some(r) = recorder.as_mut() {
            while let Some(p) = r.progress.receive()? {
                if Some(p.header.tick) > r.tick {
                    r.tick = Some(p.header.tick);
                    r.since = None;
                }
            }
        }
        if sim.ended() {
            return Ok(Flow::Stop);
        }
        let advance = match clock {
            ClockMode::Lockstep => {
                let answered = latest.is_some_and(|(t, _)| t >= sim.tick());
                let limit = if any_command {
                    opts.late_timeout
                } else {
                    opts.startup_timeout
                };
                let waited = now.saturating_duration_since(published);
                if answered && let Some(r) = recorder.as_mut() {
                    match r.holds(sim.tick(), now, limit) {
                        Hold::No => {}
                        Hold::Wait => return Ok(Flow::WaitAtMost(Duration::from_millis(50))),
                        Hold::GiveUp => {
                            tracing::warn!(
                                tick = sim.tick(),
                                recorded = ?r.tick,
                                "the recorder fell behind and stays silent; no longer waiting for it"
                            );
                            recorder = None;
                        }
                    }
                }
                if answered {
                    true
                } else if waited >= limit {
                    sim.count_late();
                    tracing::debug!(tick = sim.tick(), "late tick: no command in time");
                    true
                } else {
                    // (Late joiners get this tick's samples from the history:
                    // the harness delivers it on every heartbeat.)
                    return Ok(Flow::WaitAtMost(
                        (limit - waited).min(Duration::from_millis(50)),
                    ));
                }
            }
            ClockMode::Realtime => {
                let due = published + period;
                if now < due {
                    return Ok(Flow::WaitAtMost(due - now));
                }
                true
            }
        };
        if advance {
            let calls = sim.advance(latest);
            out.publish_calls(&sim, calls)?;
            out.publish_tick(&mut sim)?;
            sent_at = Some(now);
            let next = match clock {
                // Keep the 30 Hz grid; resynchronise after a stall longer than a tick.
                ClockMode::Realtime if now.saturating_duration_since(published) < 2 * period => {
                    published + period
                }
                _ => now,
            };
            published_at = Some(next);
            if sim.ended() {
                return Ok(Flow::Stop);
            }
        }
        Ok(match (clock, published_at) {
            (ClockMode::Realtime, Some(p)) => {
                Flow::WaitAtMost((p + period).saturating_duration_since(now))
            }
            _ => Flow::WaitAtMost(Duration::from_millis(50)),
        })
    })?;
    if reason != StopReason::Finished {
        sim.abort(match reason {
            StopReason::ParentGone => "the supervisor died",
            _ => "stopped by a signal",
        });
    }
    let wall = match (started, last_wake) {
        (Some(s), Some(e)) => e.saturating_duration_since(s).as_secs_f64(),
        _ => 0.0,
    };
    let mut report = sim.report(wall);
    report.command_latency_us = crate::report::Latency::of(&mut latencies_us);
    let mut end = RefereeEvent {
        kind_raw: RefereeKind::RunEnded.raw(),
        text: Text::new(&format!("{}: {}", report.outcome, report.reason)),
        ..Default::default()
    };
    end.header = pico_ipc_types::Header::at(sim.tick(), 0);
    out.referee.publish(end)?;
    if let Some((path, mut w)) = out.trace.take() {
        w.flush()
            .map_err(|source| SimRunError::Output { path, source })?;
    }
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
