//! `pico tap play`: the robot base of a replay. It publishes a recording into
//! the replay's own instance and compares what the set's live workers publish
//! with what the recording holds. `pico tap replay` starts it; it is not meant
//! to be run by hand.
//!
//! In lockstep, tick k goes out in the order it was made: first the base's
//! samples (scan, odometry, truth), then — once every live service the
//! recording holds a sample of tick k from, and the awaited one (`world/pose`,
//! the set's last stage), have answered it — the recorded samples of the stages
//! after them (mission, planner, drive), which the live workers may read
//! (`mission/initial-pose`) exactly as they did in the recorded run. With
//! `--speed X` every sample goes out at its robot time (header stamp) since the
//! first, divided by X: a recording of a lockstep run replays at the pace of
//! the simulated robot, not of the fast run.

use super::recording::{Reader, Record};
use super::{Replayer, TapError, contract_services, header_of, tap_node};
use pico_harness::{Flow, Instance};
use pico_ipc_types::{Header, topics};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap, VecDeque};
use std::hash::{Hash, Hasher};
use std::io::BufRead;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// How far (in ticks) a sample may arrive out of order in a recording: a
/// recorder drains its queues of at most `TAP_BUFFER` samples one by one.
const LOOKAHEAD: u64 = 2 * topics::TAP_BUFFER as u64;
/// Lockstep: how long to wait for the first tick's answer (the set starting).
const STARTUP_TIMEOUT: Duration = Duration::from_secs(30);
/// Lockstep: how long to wait for a later tick's answer before going on.
const LATE_TIMEOUT: Duration = Duration::from_secs(5);
/// Real time: how far ahead (robot time) the recording is read.
const READ_AHEAD_NS: u64 = 2_000_000_000;
/// Real time: how long to listen after the last sample went out.
const GRACE: Duration = Duration::from_secs(2);

/// What `pico tap play` was asked.
#[derive(Debug, Clone)]
pub struct PlayRequest {
    /// The recording.
    pub file: PathBuf,
    /// The services the set's workers publish: compared, never replayed.
    pub live: Vec<String>,
    /// Lockstep: the service whose answer to tick k lets tick k + 1 go out.
    pub await_service: String,
    /// Real time at this multiple of the recorded pace (lockstep when `None`).
    pub speed: Option<f64>,
    /// Where to write the comparison (JSON).
    pub report: PathBuf,
}

/// The comparison of one live service.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq, Eq)]
pub struct Compared {
    /// Samples the recording holds.
    pub recorded: u64,
    /// Samples the set published during the replay.
    pub replayed: u64,
    /// Replayed samples equal to a recorded one of the same tick (header
    /// `seq` and `pid` aside).
    pub equal: u64,
    /// Replayed samples equal to none of the recorded ones of their tick.
    pub different: u64,
    /// Replayed samples of a tick the recording holds no sample of (before
    /// the recording started, after it ended, or lost by the recorder).
    pub unrecorded: u64,
    /// Recorded samples no replayed sample equalled.
    pub missing: u64,
    /// The first tick with a different sample.
    pub first_difference_tick: Option<u64>,
}

/// What `pico tap play` writes to its report.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct PlayReport {
    /// The recording.
    pub file: String,
    /// Ticks replayed.
    pub ticks: u64,
    /// Lockstep ticks the awaited service did not answer in time.
    pub late_ticks: u64,
    /// Lockstep ticks the recording holds only part of the scan and odometry
    /// of: published, but neither awaited nor compared.
    #[serde(default)]
    pub partial_ticks: u64,
    /// Samples published, per service.
    pub published: BTreeMap<String, u64>,
    /// The comparison, per live service.
    pub compared: BTreeMap<String, Compared>,
    /// Where the recording was cut short, if it was.
    pub truncated_at: Option<u64>,
}

/// A sample's fingerprint: its bytes with the header's `seq` and `pid` (which
/// differ between any two runs) left out.
pub(crate) fn fingerprint(bytes: &[u8]) -> (u64, u64) {
    let n = core::mem::size_of::<Header>();
    let mut h = std::hash::DefaultHasher::new();
    let (tick, rest) = match header_of(bytes) {
        Some(header) => {
            (header.tick, header.stamp_ns, header.source).hash(&mut h);
            (header.tick, &bytes[n..])
        }
        None => (0, bytes),
    };
    rest.hash(&mut h);
    (tick, h.finish())
}

/// One recorded sample, decoded enough to schedule it.
struct Item {
    service: usize,
    source: u32,
    stamp_ns: u64,
    payload: Vec<u8>,
}

/// Reads a recording in tick order (within the lookahead).
struct Ticks<R: BufRead> {
    reader: Reader<R>,
    pending: BTreeMap<u64, Vec<Item>>,
    newest: u64,
    done: bool,
}

/// A record as the player schedules it, with its tick.
fn item(record: Record) -> (u64, Item) {
    let header = header_of(&record.payload).unwrap_or_default();
    (
        header.tick,
        Item {
            service: usize::from(record.service),
            source: header.source,
            stamp_ns: header.stamp_ns,
            payload: record.payload,
        },
    )
}

impl<R: BufRead> Ticks<R> {
    /// The next tick and its samples in recorded order.
    fn next_tick(&mut self) -> Result<Option<(u64, Vec<Item>)>, TapError> {
        while !self.done
            && self
                .pending
                .keys()
                .next()
                .is_none_or(|&first| self.newest < first + LOOKAHEAD)
        {
            match self.reader.next_record() {
                None => self.done = true,
                Some(Err(e)) => return Err(e.into()),
                Some(Ok(r)) => {
                    let (tick, item) = item(r);
                    self.newest = self.newest.max(tick);
                    self.pending.entry(tick).or_default().push(item);
                }
            }
        }
        Ok(self.pending.pop_first())
    }
}

/// Recorded samples of the live services, not yet equalled, by (service, tick).
#[derive(Default)]
struct Expected {
    open: HashMap<(usize, u64), Vec<u64>>,
    compared: Vec<Compared>,
}

impl Expected {
    fn recorded(&mut self, service: usize, payload: &[u8]) {
        let (tick, print) = fingerprint(payload);
        self.open.entry((service, tick)).or_default().push(print);
        self.compared[service].recorded += 1;
    }

    fn replayed(&mut self, service: usize, bytes: &[u8]) {
        let (tick, print) = fingerprint(bytes);
        let c = &mut self.compared[service];
        c.replayed += 1;
        let Some(recorded) = self.open.get_mut(&(service, tick)) else {
            c.unrecorded += 1;
            return;
        };
        if let Some(at) = recorded.iter().position(|p| *p == print) {
            recorded.swap_remove(at);
            c.equal += 1;
        } else {
            c.different += 1;
            c.first_difference_tick = Some(c.first_difference_tick.map_or(tick, |t| t.min(tick)));
        }
    }

    fn finish(&mut self) {
        for ((service, _), left) in self.open.drain() {
            self.compared[service].missing += left.len() as u64;
        }
    }
}

/// What `tap play` does with each recorded service.
enum Role {
    /// Published into the instance.
    Replayed(Box<dyn Replayer>),
    /// Produced by the set (the index into the live services): compared.
    Live(usize),
    /// Supervision traffic of the recorded set: neither.
    Skipped,
}

/// A tick sent in lockstep and not yet answered.
struct InFlight {
    tick: u64,
    sent: Instant,
    /// The recorded samples of the later stages, sent once it is answered.
    after: Vec<Item>,
    /// The live services that answer it.
    need: Vec<usize>,
}

/// The replay's base: what it publishes, what it compares, where it is.
struct Player<R: BufRead> {
    roles: Vec<Role>,
    live: Vec<Box<dyn super::Service>>,
    live_subs: Vec<Box<dyn super::Tapped>>,
    /// The recording's scan and odometry services (a whole tick has both).
    inputs: Vec<usize>,
    awaited: Option<usize>,
    ticks: Ticks<R>,
    expected: Expected,
    published: Vec<u64>,
    report: PlayReport,
    /// Per live service, the newest tick it answered.
    newest: Vec<Option<u64>>,
    last_tick: u64,
    waiting: Option<InFlight>,
    /// Real time: samples read ahead, in recorded order.
    queue: VecDeque<Item>,
    eof: bool,
    first_stamp: Option<u64>,
    drained_at: Option<Instant>,
}

impl<R: BufRead> Player<R> {
    fn publish(&mut self, item: &Item) -> Result<(), TapError> {
        if let Role::Replayed(p) = &mut self.roles[item.service] {
            p.publish(&item.payload)?;
            self.published[item.service] += 1;
        }
        Ok(())
    }

    /// Takes in what the set published.
    fn drain_live(&mut self) -> Result<(), TapError> {
        let (newest, expected) = (&mut self.newest, &mut self.expected);
        for (i, sub) in self.live_subs.iter_mut().enumerate() {
            sub.drain(&mut |s| {
                newest[i] = newest[i].max(Some(s.head().tick));
                expected.replayed(i, s.bytes());
                Ok(())
            })?;
        }
        Ok(())
    }

    /// Stops once nothing is left to wait for, at most `GRACE` after the end.
    fn linger(&mut self, now: Instant, behind: bool) -> Flow {
        let end = *self.drained_at.get_or_insert(now);
        let waited = now.saturating_duration_since(end);
        if behind && waited < GRACE {
            Flow::WaitAtMost(GRACE - waited)
        } else {
            Flow::Stop
        }
    }

    /// Lockstep: the next tick once the one in flight is answered.
    fn lockstep(&mut self, now: Instant) -> Result<Flow, TapError> {
        loop {
            if let Some(w) = self.waiting.take() {
                let slow = w
                    .need
                    .iter()
                    .find(|&&i| self.newest[i].is_none_or(|t| t < w.tick));
                if let Some(&slow) = slow {
                    let limit = if self.report.ticks == 1 {
                        STARTUP_TIMEOUT
                    } else {
                        LATE_TIMEOUT
                    };
                    let waited = now.saturating_duration_since(w.sent);
                    if waited < limit {
                        self.waiting = Some(w);
                        return Ok(Flow::WaitAtMost(limit - waited));
                    }
                    tracing::warn!(
                        tick = w.tick,
                        "no {} for this tick in time; going on",
                        self.live[slow].name()
                    );
                    self.report.late_ticks += 1;
                }
                for item in &w.after {
                    self.publish(item)?;
                }
            }
            let Some((tick, items)) = self.ticks.next_tick()? else {
                // The end: live services nothing waited for (those the
                // recording holds no samples of) may still be answering the
                // last ticks.
                let last = self.last_tick;
                let behind = self.newest.iter().any(|n| n.is_some_and(|t| t < last));
                return Ok(self.linger(now, behind));
            };
            // A tick the recording holds only part of the base's inputs of
            // (cut mid-tick at its start or end, or a sample the recorder
            // lost) cannot be answered as it was: its samples go out, but
            // nobody waits for it or compares its outputs.
            let whole = self
                .inputs
                .iter()
                .all(|&i| items.iter().any(|it| it.service == i));
            let mut after = Vec::new();
            let mut based = false;
            // What answers the tick: every live service the recording holds
            // a sample of it from, and the awaited one (the last stage: a
            // recording of perception alone still waits for the localiser,
            // which would otherwise fall behind or join late).
            let mut need = Vec::new();
            for item in items {
                match self.roles[item.service] {
                    Role::Live(i) if whole => {
                        self.expected.recorded(i, &item.payload);
                        if !need.contains(&i) {
                            need.push(i);
                        }
                    }
                    Role::Live(_) | Role::Skipped => {}
                    Role::Replayed(_) if item.source == topics::roles::SIM => {
                        based = true;
                        self.publish(&item)?;
                    }
                    Role::Replayed(_) => after.push(item),
                }
            }
            if based && whole {
                // A tick of the base: the live stages answer it.
                self.report.ticks += 1;
                self.last_tick = tick;
                if let Some(a) = self.awaited
                    && !need.contains(&a)
                {
                    need.push(a);
                }
                self.waiting = Some(InFlight {
                    tick,
                    sent: now,
                    after,
                    need,
                });
            } else {
                self.report.partial_ticks += u64::from(based);
                for item in &after {
                    self.publish(item)?;
                }
            }
        }
    }

    /// Real time: every sample at its robot time, scaled. The recorded
    /// outputs are read ahead of their time, so that they are expected before
    /// the set's answers to the same tick arrive.
    fn realtime(&mut self, now: Instant, t0: Instant, speed: f64) -> Result<Flow, TapError> {
        while !self.eof
            && self
                .queue
                .front()
                .zip(self.queue.back())
                .is_none_or(|(a, b)| b.stamp_ns < a.stamp_ns + READ_AHEAD_NS)
        {
            match self.ticks.reader.next_record() {
                None => self.eof = true,
                Some(Err(e)) => return Err(e.into()),
                Some(Ok(r)) => {
                    let (tick, item) = item(r);
                    self.report.ticks = self.report.ticks.max(tick + 1);
                    match self.roles[item.service] {
                        Role::Live(i) => self.expected.recorded(i, &item.payload),
                        Role::Skipped => {}
                        Role::Replayed(_) => self.queue.push_back(item),
                    }
                }
            }
        }
        while let Some(front) = self.queue.front() {
            let first = *self.first_stamp.get_or_insert(front.stamp_ns);
            let due =
                t0 + Duration::from_nanos(front.stamp_ns.saturating_sub(first)).div_f64(speed);
            if due > now {
                return Ok(Flow::WaitAtMost(due - now));
            }
            if let Some(item) = self.queue.pop_front() {
                self.publish(&item)?;
            }
            if !self.eof {
                // Read further ahead before going on.
                return Ok(Flow::WaitAtMost(Duration::ZERO));
            }
        }
        Ok(self.linger(now, true))
    }

    /// The comparison, with what went out.
    fn finish(mut self, kinds: &[Box<dyn super::Service>]) -> PlayReport {
        self.expected.finish();
        self.report.truncated_at = self.ticks.reader.truncated_at();
        for (s, c) in self.live.iter().zip(&self.expected.compared) {
            self.report.compared.insert(s.name().to_owned(), c.clone());
        }
        for (i, s) in kinds.iter().enumerate() {
            if let Role::Replayed(_) = self.roles[i] {
                self.report
                    .published
                    .insert(s.name().to_owned(), self.published[i]);
            }
        }
        self.report
    }
}

/// Runs the replay's base until the recording is through.
#[allow(clippy::disallowed_methods)] // real-time pacing and lockstep time-outs are wall-clock
pub fn play(req: &PlayRequest) -> Result<PlayReport, TapError> {
    let reader = Reader::open(&req.file)?;
    let kinds = contract_services(&reader, &req.file)?;
    let name = std::env::var("PICO_INSTANCE").map_err(|_| {
        TapError::BadInput(
            "pico tap play is the base of a replay: run it through `pico tap replay`".into(),
        )
    })?;
    let instance = Instance::new(&name).map_err(|e| TapError::BadInput(e.to_string()))?;
    let mut node = tap_node(&instance, topics::roles::REPLAY)?;
    // The set's outputs are watched whether or not the recording holds them.
    let live = super::select(&req.live)?;
    let live_subs = live
        .iter()
        .map(|s| s.subscribe(&mut node))
        .collect::<Result<Vec<_>, _>>()?;
    let mut roles = Vec::with_capacity(kinds.len());
    for s in &kinds {
        roles.push(
            if let Some(i) = live.iter().position(|l| l.name() == s.name()) {
                Role::Live(i)
            } else if s.name() == topics::HEARTBEAT.name || s.name() == topics::ALERT.name {
                Role::Skipped
            } else {
                Role::Replayed(s.publisher(&mut node)?)
            },
        );
    }
    let awaited = live.iter().position(|s| s.name() == req.await_service);
    if req.speed.is_none() && awaited.is_none() {
        return Err(TapError::BadInput(format!(
            "--await {}: a lockstep replay waits for one of the --live services",
            req.await_service
        )));
    }
    // The base's samples a tick needs whole to be answered: the laser scan
    // and the odometry (perception needs both), where the recording has them.
    let inputs = [topics::SCAN.name, topics::ODOMETRY.name]
        .iter()
        .filter_map(|n| kinds.iter().position(|k| k.name() == *n))
        .collect();
    let mut player = Player {
        roles,
        expected: Expected {
            compared: vec![Compared::default(); live.len()],
            ..Default::default()
        },
        newest: vec![None; live.len()],
        live,
        live_subs,
        inputs,
        awaited,
        ticks: Ticks {
            reader,
            pending: BTreeMap::new(),
            newest: 0,
            done: false,
        },
        published: vec![0; kinds.len()],
        report: PlayReport {
            file: req.file.display().to_string(),
            ..Default::default()
        },
        last_tick: 0,
        waiting: None,
        queue: VecDeque::new(),
        eof: false,
        first_stamp: None,
        drained_at: None,
    };
    let mut start: Option<Instant> = None;
    node.run(|wake| -> Result<Flow, TapError> {
        let t0 = *start.get_or_insert(wake.now);
        player.drain_live()?;
        match req.speed {
            None => player.lockstep(wake.now),
            Some(speed) => player.realtime(wake.now, t0, speed),
        }
    })?;
    let report = player.finish(&kinds);
    let json = serde_json::to_string_pretty(&report).map_err(std::io::Error::other)?;
    std::fs::write(&req.report, json + "\n")
        .map_err(|e| TapError::BadInput(format!("cannot write {}: {e}", req.report.display())))?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::services;
    use pico_ipc_types::{LocaliserStatus, Pose};
    use zerocopy::IntoBytes;

    #[test]
    fn fingerprints_ignore_seq_and_pid_only() {
        let mut a = Pose::new(1.0, 2.0, 0.5, LocaliserStatus::Tracking);
        a.header = Header::at(7, 700);
        let mut b = a;
        b.header.seq = 99;
        b.header.pid = 1234;
        assert_eq!(fingerprint(a.as_bytes()), fingerprint(b.as_bytes()));
        assert_eq!(fingerprint(a.as_bytes()).0, 7);
        let mut c = a;
        c.x_m += 1e-9;
        assert_ne!(fingerprint(a.as_bytes()), fingerprint(c.as_bytes()));
        let mut d = a;
        d.header.stamp_ns += 1;
        assert_ne!(fingerprint(a.as_bytes()), fingerprint(d.as_bytes()));
    }

    #[test]
    fn every_sample_starts_with_its_header() {
        let mut checked = 0;
        for s in services() {
            let bytes = vec![0u8; s.size()];
            // All-zero bytes are a valid sample of some services only; the
            // header's place is what matters here.
            if let Ok(sample) = s.decode(&bytes) {
                assert_eq!(
                    sample.head() as *const Header as *const u8,
                    sample.bytes().as_ptr(),
                    "{}",
                    s.name()
                );
                checked += 1;
            }
        }
        assert!(checked >= 12, "only {checked} services checked");
    }

    #[test]
    fn expected_counts_equal_different_missing_and_unrecorded() {
        let mut e = Expected {
            compared: vec![Compared::default()],
            ..Default::default()
        };
        let pose = |tick: u64, x: f64| {
            let mut p = Pose::new(x, 0.0, 0.0, LocaliserStatus::Tracking);
            p.header = Header::at(tick, tick * 10);
            p
        };
        for t in 0..3 {
            e.recorded(0, pose(t, 1.0).as_bytes());
        }
        e.replayed(0, pose(0, 1.0).as_bytes());
        e.replayed(0, pose(1, 1.5).as_bytes());
        // A tick the recording holds nothing of is counted, not compared.
        e.replayed(0, pose(9, 1.0).as_bytes());
        e.finish();
        let c = &e.compared[0];
        assert_eq!(
            (
                c.recorded,
                c.replayed,
                c.equal,
                c.different,
                c.missing,
                c.unrecorded
            ),
            (3, 3, 1, 1, 2, 1)
        );
        assert_eq!(c.first_difference_tick, Some(1));
    }
}
