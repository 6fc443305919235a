//! `pico tap`: attach to a running set, look, detach. A tap only subscribes:
//! it never publishes into the instance it watches, and since every topic
//! overwrites a slow subscriber's oldest samples, a tap never slows a
//! publisher — it loses its own samples, never the robot's.

use pico_harness::{Flow, HarnessError, Instance, Node, NodeArgs, Subscriber};
use pico_ipc_types::*;
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::io::Write;
use std::time::{Duration, Instant};

/// A sample the tap can show: a one-line JSON summary (big arrays shortened).
pub trait Show {
    /// The summary.
    fn show(&self) -> Value;
}

fn header(h: &Header) -> Value {
    json!({"tick": h.tick, "t_s": h.stamp_s(), "seq": h.seq, "pid": h.pid})
}

impl Show for RawScan {
    fn show(&self) -> Value {
        let r = self.ranges();
        let valid: Vec<f32> = r.iter().copied().filter(|v| *v > 0.1).collect();
        json!({"header": header(&self.header), "beams": r.len(), "returns_over_0.1_m": valid.len(),
               "min_m": valid.iter().copied().fold(f32::INFINITY, f32::min), "max_m": valid.iter().copied().fold(0.0, f32::max)})
    }
}
impl Show for Odometry {
    fn show(&self) -> Value {
        json!({"header": header(&self.header), "x_m": self.x_m, "y_m": self.y_m, "yaw_rad": self.yaw_rad})
    }
}
impl Show for ConditionedScan {
    fn show(&self) -> Value {
        json!({"header": header(&self.header), "points": self.beams().len(), "filtered": self.filtered})
    }
}
impl Show for ConditionedOdometry {
    fn show(&self) -> Value {
        json!({"header": header(&self.header), "x_m": self.x_m, "y_m": self.y_m, "yaw_rad": self.yaw_rad,
               "dx_m": self.dx_m, "dy_m": self.dy_m, "dyaw_rad": self.dyaw_rad})
    }
}
impl Show for Features {
    fn show(&self) -> Value {
        let seg: Vec<Value> = self
            .segments()
            .iter()
            .map(|s| json!([s.x0_m, s.y0_m, s.x1_m, s.y1_m]))
            .collect();
        let cor: Vec<Value> = self
            .corners()
            .iter()
            .map(|c| json!([c.x_m, c.y_m, c.kind().map(|k| k.name()).unwrap_or("?")]))
            .collect();
        let gap: Vec<Value> = self
            .gaps()
            .iter()
            .map(|g| json!([g.x0_m, g.y0_m, g.x1_m, g.y1_m]))
            .collect();
        json!({"header": header(&self.header), "segments_robot_frame": seg, "corners": cor, "gaps": gap, "dead_spots": self.dead_spots})
    }
}
impl Show for Pose {
    fn show(&self) -> Value {
        json!({"header": header(&self.header), "x_m": self.x_m, "y_m": self.y_m, "yaw_rad": self.yaw_rad,
               "status": self.status().map(|s| s.name()).unwrap_or("?"), "localiser": self.localiser_id, "generation": self.generation})
    }
}
impl Show for InitialPose {
    fn show(&self) -> Value {
        json!({"header": header(&self.header), "x_m": self.x_m, "y_m": self.y_m, "yaw_rad": self.yaw_rad, "yaw_known": self.yaw_known == 1})
    }
}
impl Show for Route {
    fn show(&self) -> Value {
        let ids: Vec<u32> = self.points().iter().map(|p| p.id).collect();
        json!({"header": header(&self.header), "status": self.status().map(|s| s.name()).unwrap_or("?"), "goal": self.goal, "points": ids, "length_m": self.length_m})
    }
}
impl Show for MissionGoal {
    fn show(&self) -> Value {
        json!({"header": header(&self.header), "active": self.active == 1, "goal": self.goal, "blocked": self.blocked()})
    }
}
impl Show for DriveTarget {
    fn show(&self) -> Value {
        json!({"header": header(&self.header), "mode": self.mode().map(|m| m.name()).unwrap_or("?"), "x_m": self.x_m, "y_m": self.y_m,
               "yaw_rad": self.yaw_rad, "v": [self.vx_mps, self.vy_mps, self.wz_radps], "avoid": self.avoid == 1})
    }
}
impl Show for BaseCommand {
    fn show(&self) -> Value {
        json!({"header": header(&self.header), "vx_mps": self.vx_mps, "vy_mps": self.vy_mps, "wz_radps": self.wz_radps})
    }
}
impl Show for MissionState {
    fn show(&self) -> Value {
        json!({"header": header(&self.header), "event": self.event().map(|e| e.name()).unwrap_or("?"),
               "from": self.from.as_str(), "to": self.to.as_str(), "text": self.text.as_str(), "cabinet": self.cabinet})
    }
}
impl Show for Heartbeat {
    fn show(&self) -> Value {
        json!({"header": header(&self.header), "worker": self.name.as_str(), "health": self.health().map(|h| h.name()).unwrap_or("?"),
               "steps": self.steps, "published": self.published, "rejected": self.rejected})
    }
}
impl Show for SupervisorAlert {
    fn show(&self) -> Value {
        json!({"header": header(&self.header), "kind": self.kind().map(|k| k.name()).unwrap_or("?"), "standstill_s": self.standstill_s, "text": self.text.as_str()})
    }
}
impl Show for SimTruth {
    fn show(&self) -> Value {
        json!({"header": header(&self.header), "x_m": self.x_m, "y_m": self.y_m, "yaw_rad": self.yaw_rad, "people": self.people()})
    }
}
impl Show for RefereeEvent {
    fn show(&self) -> Value {
        json!({"header": header(&self.header), "kind": self.kind().map(|k| k.name()).unwrap_or("?"), "value": self.value, "text": self.text.as_str()})
    }
}

/// Calls `$f!(topic)` for every topic of the contract.
macro_rules! for_each_topic {
    ($f:ident) => {
        $f!(topics::SCAN);
        $f!(topics::ODOMETRY);
        $f!(topics::TRUTH);
        $f!(topics::REFEREE);
        $f!(topics::PERCEPTION_SCAN);
        $f!(topics::PERCEPTION_ODOMETRY);
        $f!(topics::FEATURES);
        $f!(topics::POSE);
        $f!(topics::INITIAL_POSE);
        $f!(topics::ROUTE);
        $f!(topics::GOAL);
        $f!(topics::DRIVE_TARGET);
        $f!(topics::MISSION_STATE);
        $f!(topics::BASE_COMMAND);
        $f!(topics::HEARTBEAT);
        $f!(topics::ALERT);
    };
}

/// A type-erased subscription: drains its queue into shown samples.
trait Tapped {
    fn name(&self) -> &'static str;
    fn drain(&mut self, out: &mut Vec<Value>) -> Result<(), HarnessError>;
}

struct Tap<T: Show + pico_harness::Payload>(Subscriber<T>);

impl<T: Show + pico_harness::Payload> Tapped for Tap<T> {
    fn name(&self) -> &'static str {
        self.0.topic().name
    }
    fn drain(&mut self, out: &mut Vec<Value>) -> Result<(), HarnessError> {
        while let Some(s) = self.0.receive()? {
            out.push(s.show());
        }
        Ok(())
    }
}

/// Why a tap could not attach.
#[derive(Debug, thiserror::Error)]
pub enum TapError {
    /// No set runs, or several and none was named.
    #[error(transparent)]
    Instance(#[from] crate::client::ClientError),
    /// A service that is not in the contract.
    #[error("no service `{0}`; `pico tap list` shows the services")]
    UnknownService(String),
    /// Shared memory failed.
    #[error(transparent)]
    Harness(#[from] HarnessError),
    /// Printing failed.
    #[error("cannot print: {0}")]
    Io(#[from] std::io::Error),
}

fn attach(instance: &Instance, only: &[String]) -> Result<(Node, Vec<Box<dyn Tapped>>), TapError> {
    let args = NodeArgs {
        instance: instance.name().to_owned(),
        worker_name: Some("pico-tap".into()),
        clock: pico_harness::ClockMode::Realtime,
        heartbeat_ms: 0,
        supervisor_pid: None,
    };
    let mut node = Node::new(&args, topics::roles::OTHER)?;
    let mut taps: Vec<Box<dyn Tapped>> = Vec::new();
    macro_rules! add {
        ($t:expr) => {
            if only.is_empty() || only.iter().any(|s| s == $t.name) {
                taps.push(Box::new(Tap(node.subscribe(&$t)?)));
            }
        };
    }
    for_each_topic!(add);
    for s in only {
        if !taps.iter().any(|t| t.name() == s) {
            return Err(TapError::UnknownService(s.clone()));
        }
    }
    Ok((node, taps))
}

fn human(service: &str, v: &Value) -> String {
    let tick = v["header"]["tick"].as_u64().unwrap_or(0);
    let t = v["header"]["t_s"].as_f64().unwrap_or(0.0);
    if service == topics::MISSION_STATE.name && v["event"] == "Transition" {
        return format!(
            "[{t:8.2} s] {service} {} → {}: {}",
            v["from"].as_str().unwrap_or(""),
            v["to"].as_str().unwrap_or(""),
            v["text"].as_str().unwrap_or("")
        );
    }
    let mut body = v.clone();
    if let Some(o) = body.as_object_mut() {
        o.remove("header");
    }
    format!("[{t:8.2} s] {service} tick {tick}: {body}")
}

/// `pico tap echo SERVICE…`: prints samples (readably, or as JSON lines).
pub fn echo(
    instance: Option<&str>,
    services: &[String],
    count: Option<u64>,
    as_json: bool,
) -> Result<(), TapError> {
    let instance = crate::client::pick_instance(instance)?;
    let (mut node, mut taps) = attach(&instance, services)?;
    let mut printed = 0u64;
    let mut out = std::io::stdout().lock();
    let mut buf = Vec::new();
    node.run(|_wake| -> Result<Flow, TapError> {
        for t in taps.iter_mut() {
            buf.clear();
            t.drain(&mut buf)?;
            for v in &buf {
                if as_json {
                    writeln!(out, "{}", json!({"service": t.name(), "sample": v}))?;
                } else {
                    writeln!(out, "{}", human(t.name(), v))?;
                }
                printed += 1;
                if count.is_some_and(|c| printed >= c) {
                    return Ok(Flow::Stop);
                }
            }
        }
        out.flush()?;
        Ok(Flow::WaitAtMost(Duration::from_millis(100)))
    })?;
    Ok(())
}

/// `pico tap hz [SERVICE…]` and `pico tap list`: rates over a window, every
/// `period`, `rounds` times (0 = until stopped).
#[allow(clippy::disallowed_methods)] // rates are wall-clock rates
pub fn hz(
    instance: Option<&str>,
    services: &[String],
    rounds: u32,
    in_place: bool,
) -> Result<(), TapError> {
    let instance = crate::client::pick_instance(instance)?;
    let (mut node, mut taps) = attach(&instance, services)?;
    let period = Duration::from_secs(1);
    let mut stats: BTreeMap<&'static str, (u64, Option<Instant>, Duration, Duration)> =
        BTreeMap::new();
    let mut window = Instant::now();
    let mut done = 0u32;
    let mut buf = Vec::new();
    let mut out = std::io::stdout().lock();
    node.run(|wake| -> Result<Flow, TapError> {
        for t in taps.iter_mut() {
            buf.clear();
            t.drain(&mut buf)?;
            let e = stats
                .entry(t.name())
                .or_insert((0, None, Duration::MAX, Duration::ZERO));
            for _ in &buf {
                if let Some(last) = e.1 {
                    let gap = wake.now.saturating_duration_since(last);
                    e.2 = e.2.min(gap);
                    e.3 = e.3.max(gap);
                }
                e.0 += 1;
                e.1 = Some(wake.now);
            }
        }
        if wake.now.saturating_duration_since(window) >= period {
            let secs = wake.now.saturating_duration_since(window).as_secs_f64();
            if in_place {
                write!(out, "\x1b[2J\x1b[H")?;
            }
            writeln!(
                out,
                "instance `{}` — {:<22} {:>9} {:>10} {:>10} {:>10}",
                instance.name(),
                "service",
                "rate Hz",
                "min gap",
                "max gap",
                "last"
            )?;
            for t in taps.iter() {
                let (n, last, lo, hi) = stats.get(t.name()).copied().unwrap_or((
                    0,
                    None,
                    Duration::MAX,
                    Duration::ZERO,
                ));
                let age = last.map_or("never".to_owned(), |l| {
                    format!(
                        "{:.0} ms",
                        wake.now.saturating_duration_since(l).as_secs_f64() * 1e3
                    )
                });
                let gap = |d: Duration| {
                    if d == Duration::MAX || n < 2 {
                        "-".to_owned()
                    } else {
                        format!("{:.1} ms", d.as_secs_f64() * 1e3)
                    }
                };
                writeln!(
                    out,
                    "{:<45} {:>9.1} {:>10} {:>10} {:>10}",
                    t.name(),
                    n as f64 / secs,
                    gap(lo),
                    gap(hi),
                    age
                )?;
            }
            out.flush()?;
            for v in stats.values_mut() {
                *v = (0, v.1, Duration::MAX, Duration::ZERO);
            }
            window = wake.now;
            done += 1;
            if rounds > 0 && done >= rounds {
                return Ok(Flow::Stop);
            }
        }
        Ok(Flow::WaitAtMost(Duration::from_millis(50)))
    })?;
    Ok(())
}
