//! `pico tap`: attach to a running set, look, record, detach; replay a
//! recording into a fresh set. A tap only subscribes: it never publishes into
//! the instance it watches, and since every topic overwrites a slow
//! subscriber's oldest samples, a tap never slows a publisher — it loses its
//! own samples, never the robot's. Taps subscribe with a queue of
//! [`TAP_BUFFER`](pico_ipc_types::topics::TAP_BUFFER) samples, so that a
//! recorder keeps up with a lockstep run.

pub mod channels;
pub mod guard;
pub mod live;
pub mod mcap;
pub mod play;
pub mod record;
pub mod recording;
pub mod replay;
pub mod seen;
mod show;
pub mod view;

use pico_harness::{Flow, HarnessError, Instance, Node, NodeArgs, Payload, Publisher, Subscriber};
use pico_ipc_types::topics::TAP_BUFFER;
use pico_ipc_types::*;
use serde_json::{Value, json};
pub use show::Show;
use std::collections::BTreeMap;
use std::io::Write;
use std::time::{Duration, Instant};
use zerocopy::{FromBytes, Immutable, IntoBytes, KnownLayout};

/// Calls `$f!(topic)` for every topic of the contract.
macro_rules! for_each_topic {
    ($f:ident) => {
        $f!(topics::SCAN);
        $f!(topics::ODOMETRY);
        $f!(topics::TRUTH);
        $f!(topics::REFEREE);
        $f!(topics::PERCEPTION_SCAN);
        $f!(topics::PERCEPTION_ODOMETRY);
        $f!(topics::TRACKS);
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

/// What the tap needs of a sample type: it travels through the harness, it
/// can be shown, and it is its own byte image (no padding, any bytes valid).
pub trait TapPayload: Payload + Show + IntoBytes + FromBytes + Immutable + KnownLayout {}
impl<T: Payload + Show + IntoBytes + FromBytes + Immutable + KnownLayout> TapPayload for T {}

/// A sample of any service, as the tap handles it.
pub trait Sample {
    /// The sample's byte image.
    fn bytes(&self) -> &[u8];
    /// Its header.
    fn head(&self) -> &Header;
    /// Its summary for printing.
    fn summary(&self) -> Value;
}

impl<T: TapPayload> Sample for T {
    fn bytes(&self) -> &[u8] {
        self.as_bytes()
    }
    fn head(&self) -> &Header {
        Validate::header(self)
    }
    fn summary(&self) -> Value {
        self.show()
    }
}

/// One service of the contract, type-erased.
pub trait Service: Sync {
    /// The service name.
    fn name(&self) -> &'static str;
    /// The sample's type name in the contract (`pico.v1.…`).
    fn type_name(&self) -> &'static str;
    /// The sample's size in bytes.
    fn size(&self) -> usize;
    /// A tap's subscription (queue of `TAP_BUFFER`).
    fn subscribe(&self, node: &mut Node) -> Result<Box<dyn Tapped>, HarnessError>;
    /// A publisher for replay.
    fn publisher(&self, node: &mut Node) -> Result<Box<dyn Replayer>, HarnessError>;
    /// The sample a byte image holds, if it is one of this service's valid samples.
    fn decode(&self, bytes: &[u8]) -> Result<Box<dyn Sample>, String>;
    /// How a recording's header names the service.
    fn entry(&self) -> recording::ServiceEntry {
        recording::ServiceEntry {
            name: self.name().to_owned(),
            type_name: self.type_name().to_owned(),
            size: self.size() as u32,
        }
    }
}

struct Of<T>(Topic<T>);

impl<T: TapPayload> Service for Of<T> {
    fn name(&self) -> &'static str {
        self.0.name
    }
    fn type_name(&self) -> &'static str {
        // SAFETY: only reads the name the contract's derive gave the type.
        unsafe { <T as ZeroCopySend>::type_name() }
    }
    fn size(&self) -> usize {
        core::mem::size_of::<T>()
    }
    fn subscribe(&self, node: &mut Node) -> Result<Box<dyn Tapped>, HarnessError> {
        Ok(Box::new(Tap(
            node.subscribe_with_buffer(&self.0, TAP_BUFFER)?
        )))
    }
    fn publisher(&self, node: &mut Node) -> Result<Box<dyn Replayer>, HarnessError> {
        Ok(Box::new(Replay(node.publisher(&self.0)?)))
    }
    fn decode(&self, bytes: &[u8]) -> Result<Box<dyn Sample>, String> {
        let value = T::read_from_bytes(bytes).map_err(|_| {
            format!(
                "{} bytes are no {} ({} bytes)",
                bytes.len(),
                self.type_name(),
                self.size()
            )
        })?;
        value.validate().map_err(|e| e.to_string())?;
        Ok(Box::new(value))
    }
}

/// The header a sample's byte image starts with (every sample's first field).
pub(crate) fn header_of(bytes: &[u8]) -> Option<Header> {
    <Header as FromBytes>::read_from_prefix(bytes)
        .ok()
        .map(|(h, _)| h)
}

/// The services a recording names, matched to this build's contract; an
/// error names the first one it does not share.
pub(crate) fn contract_services<R: std::io::BufRead>(
    reader: &recording::Reader<R>,
    path: &std::path::Path,
) -> Result<Vec<Box<dyn Service>>, TapError> {
    let mut all = services();
    let mut out = Vec::new();
    for entry in &reader.header().services {
        let header_err = |detail: String| recording::RecordingError::Header {
            path: path.to_owned(),
            detail,
        };
        let Some(at) = all.iter().position(|s| s.name() == entry.name) else {
            return Err(header_err(format!(
                "service `{}` is not in this pico's contract",
                entry.name
            ))
            .into());
        };
        let s = all.swap_remove(at);
        if s.entry() != *entry {
            return Err(header_err(format!(
                "service `{}` was recorded as {} of {} bytes; this pico's is {} of {} bytes (another version recorded it)",
                entry.name,
                entry.type_name,
                entry.size,
                s.type_name(),
                s.size()
            ))
            .into());
        }
        out.push(s);
    }
    Ok(out)
}

/// Notices, at most once a second, that the set a tap watches has stopped.
pub(crate) struct SetWatch<'a> {
    instance: &'a Instance,
    checked: Instant,
}

impl<'a> SetWatch<'a> {
    /// Watches `instance` from `now`.
    pub(crate) fn new(instance: &'a Instance, now: Instant) -> Self {
        Self {
            instance,
            checked: now,
        }
    }

    /// Whether the set's supervisor is gone (checked when a second has passed).
    pub(crate) fn gone(&mut self, now: Instant) -> bool {
        if now.saturating_duration_since(self.checked) < Duration::from_secs(1) {
            return false;
        }
        self.checked = now;
        !pico_supervisor::supervise::supervisor_alive(self.instance)
    }
}

/// Every service of the contract, in a fixed order.
pub fn services() -> Vec<Box<dyn Service>> {
    let mut all: Vec<Box<dyn Service>> = Vec::new();
    macro_rules! add {
        ($t:expr) => {
            all.push(Box::new(Of($t)));
        };
    }
    for_each_topic!(add);
    all
}

/// A tap's subscription to one service.
pub trait Tapped {
    /// The service name.
    fn name(&self) -> &'static str;
    /// Hands every queued sample to `each`, oldest first.
    fn drain(
        &mut self,
        each: &mut dyn FnMut(&dyn Sample) -> Result<(), TapError>,
    ) -> Result<(), TapError>;
    /// The service's publishers and subscribers now (this one included).
    fn ports(&self) -> (usize, usize);
}

struct Tap<T: TapPayload>(Subscriber<T>);

impl<T: TapPayload> Tapped for Tap<T> {
    fn name(&self) -> &'static str {
        self.0.topic().name
    }
    fn drain(
        &mut self,
        each: &mut dyn FnMut(&dyn Sample) -> Result<(), TapError>,
    ) -> Result<(), TapError> {
        while let Some(s) = self.0.receive()? {
            each(&*s)?;
        }
        Ok(())
    }
    fn ports(&self) -> (usize, usize) {
        self.0.ports()
    }
}

/// Replay's publisher on one service.
pub trait Replayer {
    /// Publishes the sample a byte image holds (checked by the caller with
    /// [`Service::decode`]); the header's `seq`, `source` and `pid` become
    /// the replay's own.
    fn publish(&mut self, bytes: &[u8]) -> Result<(), TapError>;
}

struct Replay<T: TapPayload>(Publisher<T>);

impl<T: TapPayload> Replayer for Replay<T> {
    fn publish(&mut self, bytes: &[u8]) -> Result<(), TapError> {
        let value = T::read_from_bytes(bytes).map_err(|_| {
            TapError::Replay(format!(
                "a {} byte sample for {}",
                bytes.len(),
                self.0.topic().name
            ))
        })?;
        self.0.publish(value)?;
        Ok(())
    }
}

/// Why a tap could not attach, record or replay.
#[derive(Debug, thiserror::Error)]
pub enum TapError {
    /// No set runs, or several and none was named.
    #[error(transparent)]
    Instance(#[from] pico_supervisor::client::ClientError),
    /// A service that is not in the contract.
    #[error("no service `{0}`; `pico tap list` shows the services")]
    UnknownService(String),
    /// A recording that cannot be read (bad input: exit status 2).
    #[error(transparent)]
    Recording(#[from] recording::RecordingError),
    /// Other bad input: an output file that exists, a bad option (exit status 2).
    #[error("{0}")]
    BadInput(String),
    /// Shared memory failed.
    #[error(transparent)]
    Harness(#[from] HarnessError),
    /// Replay could not go on.
    #[error("replay: {0}")]
    Replay(String),
    /// Printing or writing failed.
    #[error("{0}")]
    Io(#[from] std::io::Error),
}

impl TapError {
    /// Whether the error is the user's input (exit status 2).
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            TapError::UnknownService(_) | TapError::Recording(_) | TapError::BadInput(_)
        )
    }
}

/// The options of a tap's node: no heartbeats, so that it publishes nothing,
/// unless the supervisor started it as a worker of the set (`PICO_WORKER`).
pub(crate) fn tap_node(instance: &Instance, role: u32) -> Result<Node, HarnessError> {
    let supervised = std::env::var("PICO_WORKER").ok();
    let args = NodeArgs {
        check: false,
        standstill_warn_s: 15.0,
        standstill_escalate_s: 20.0,
        lockstep_spin_us: 0,
        instance: instance.name().to_owned(),
        heartbeat_ms: if supervised.is_some() { 100 } else { 0 },
        worker_name: Some(supervised.unwrap_or_else(|| "pico-tap".into())),
        clock: pico_harness::ClockMode::Realtime,
        supervisor_pid: std::env::var("PICO_SUPERVISOR_PID")
            .ok()
            .and_then(|p| p.parse().ok()),
    };
    Node::new(&args, role)
}

/// Checks that every name in `only` is a service; all services when empty.
pub(crate) fn select(only: &[String]) -> Result<Vec<Box<dyn Service>>, TapError> {
    if let Some(bad) = only
        .iter()
        .find(|s| !services().iter().any(|t| t.name() == s.as_str()))
    {
        return Err(TapError::UnknownService(bad.clone()));
    }
    Ok(services()
        .into_iter()
        .filter(|t| only.is_empty() || only.iter().any(|s| s == t.name()))
        .collect())
}

fn attach(instance: &Instance, only: &[String]) -> Result<(Node, Vec<Box<dyn Tapped>>), TapError> {
    let chosen = select(only)?;
    let mut node = tap_node(instance, topics::roles::OTHER)?;
    let taps = chosen
        .iter()
        .map(|s| s.subscribe(&mut node))
        .collect::<Result<_, _>>()?;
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
    let instance = pico_supervisor::client::pick_instance(instance)?;
    let (mut node, mut taps) = attach(&instance, services)?;
    let mut printed = 0u64;
    let mut out = std::io::stdout().lock();
    let mut buf = Vec::new();
    node.run(|_wake| -> Result<Flow, TapError> {
        for t in taps.iter_mut() {
            buf.clear();
            t.drain(&mut |s| {
                buf.push(s.summary());
                Ok(())
            })?;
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

/// Arrivals on one service within a window.
#[derive(Debug, Clone, Copy)]
struct Rate {
    count: u64,
    last: Option<Instant>,
    min_gap: Duration,
    max_gap: Duration,
    sum_gap: Duration,
    gaps: u32,
}

impl Default for Rate {
    fn default() -> Self {
        Self {
            count: 0,
            last: None,
            min_gap: Duration::MAX,
            max_gap: Duration::ZERO,
            sum_gap: Duration::ZERO,
            gaps: 0,
        }
    }
}

impl Rate {
    /// A sample arrived at wake-up `now`; only the first of a wake-up's
    /// batch measures an interval (the others arrived together with it).
    fn arrived(&mut self, now: Instant, first_of_batch: bool) {
        if let (Some(last), true) = (self.last, first_of_batch) {
            let gap = now.saturating_duration_since(last);
            self.min_gap = self.min_gap.min(gap);
            self.max_gap = self.max_gap.max(gap);
            self.sum_gap += gap;
            self.gaps += 1;
        }
        self.count += 1;
        self.last = Some(now);
    }

    fn mean_gap(&self) -> Duration {
        if self.gaps == 0 {
            Duration::MAX
        } else {
            self.sum_gap / self.gaps
        }
    }

    fn gap(&self, d: Duration) -> String {
        if self.gaps == 0 || d == Duration::MAX {
            "-".to_owned()
        } else {
            format!("{:.1} ms", d.as_secs_f64() * 1e3)
        }
    }
}

/// `pico tap hz [SERVICE…]` and `pico tap list`: per service its sample type,
/// publishers and subscribers (this tap not counted), rate and intervals over a
/// one-second window, and the age of its last sample; `rounds` windows
/// (0 = until stopped), redrawn in place when asked.
#[allow(clippy::disallowed_methods)] // rates are wall-clock rates
pub fn hz(
    instance: Option<&str>,
    services: &[String],
    rounds: u32,
    in_place: bool,
) -> Result<(), TapError> {
    let instance = pico_supervisor::client::pick_instance(instance)?;
    let chosen = select(services)?;
    let (mut node, mut taps) = attach(&instance, services)?;
    let period = Duration::from_secs(1);
    let mut stats: BTreeMap<&'static str, Rate> = BTreeMap::new();
    let mut window = Instant::now();
    let mut done = 0u32;
    let mut out = std::io::stdout().lock();
    node.run(|wake| -> Result<Flow, TapError> {
        for t in taps.iter_mut() {
            let e = stats.entry(t.name()).or_default();
            let mut first = true;
            t.drain(&mut |_| {
                e.arrived(wake.now, first);
                first = false;
                Ok(())
            })?;
        }
        if wake.now.saturating_duration_since(window) < period {
            return Ok(Flow::WaitAtMost(Duration::from_millis(50)));
        }
        let secs = wake.now.saturating_duration_since(window).as_secs_f64();
        if in_place {
            write!(out, "\x1b[2J\x1b[H")?;
        }
        writeln!(out, "instance `{}`", instance.name())?;
        writeln!(
            out,
            "{:<22} {:<26} {:>4} {:>4} {:>9} {:>10} {:>10} {:>10} {:>10}",
            "service", "type", "pubs", "subs", "rate Hz", "mean gap", "min gap", "max gap", "last"
        )?;
        for (t, s) in taps.iter().zip(&chosen) {
            let r = stats.get(t.name()).copied().unwrap_or_default();
            let (pubs, subs) = t.ports();
            let age = r.last.map_or("never".to_owned(), |l| {
                format!(
                    "{:.0} ms",
                    wake.now.saturating_duration_since(l).as_secs_f64() * 1e3
                )
            });
            writeln!(
                out,
                "{:<22} {:<26} {:>4} {:>4} {:>9.1} {:>10} {:>10} {:>10} {:>10}",
                t.name(),
                s.type_name(),
                pubs,
                subs.saturating_sub(1),
                r.count as f64 / secs,
                r.gap(r.mean_gap()),
                r.gap(r.min_gap),
                r.gap(r.max_gap),
                age
            )?;
        }
        out.flush()?;
        for v in stats.values_mut() {
            *v = Rate {
                last: v.last,
                ..Rate::default()
            };
        }
        window = wake.now;
        done += 1;
        Ok(if rounds > 0 && done >= rounds {
            Flow::Stop
        } else {
            Flow::WaitAtMost(Duration::from_millis(50))
        })
    })?;
    Ok(())
}
