//! `pico tap record FILE [SERVICE…]`: every sample of the chosen services,
//! with its arrival time, into one recording (see [`super::recording`]), or
//! into MCAP (see [`super::mcap`]) when the file's name ends in `.mcap`.

use super::recording::{RecordingHeader, Writer, native_endian};
use super::{SetWatch, TapError, attach, select};
use pico_harness::{Flow, Instance};
use pico_ipc_types::topics;
use std::collections::HashMap;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// At most this much of a recording is lost when the recorder dies.
const FLUSH_EVERY: Duration = Duration::from_millis(500);

/// What `pico tap record` was asked.
#[derive(Debug, Clone)]
pub struct RecordRequest {
    /// The recording to write (must not exist).
    pub file: PathBuf,
    /// Services to record (all when empty).
    pub services: Vec<String>,
    /// Stop after this many seconds (wall time).
    pub seconds: Option<f64>,
    /// The scenario the instance runs, noted in the header for replay
    /// (default: the one its supervisor noted).
    pub scenario: Option<PathBuf>,
    /// The scenario's seed (default: the one its supervisor noted).
    pub seed: Option<u64>,
    /// Publish how far the recording has got, for a lockstep simulator that
    /// waits for it (`pico run --record`).
    pub hold_lockstep: bool,
}

/// What a recording got.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RecordSummary {
    /// Samples written.
    pub records: u64,
    /// Bytes written.
    pub bytes: u64,
    /// Samples the recorder missed, per service (gaps in a publisher's `seq`).
    pub lost: Vec<(String, u64)>,
}

/// Counts the gaps in each publisher's sequence numbers.
#[derive(Debug, Default)]
struct Gaps {
    last: HashMap<(usize, u32), u64>,
    lost: Vec<u64>,
}

impl Gaps {
    fn saw(&mut self, service: usize, pid: u32, seq: u64) {
        if self.lost.len() <= service {
            self.lost.resize(service + 1, 0);
        }
        if let Some(prev) = self.last.insert((service, pid), seq)
            && seq > prev + 1
        {
            self.lost[service] += seq - prev - 1;
        }
    }
}

/// Where the samples a tap follows go.
pub(crate) trait Out {
    /// Takes one sample of service `index` (`service` by name) that arrived
    /// `arrival_ns` after the tap started.
    fn take(
        &mut self,
        index: usize,
        service: &str,
        arrival_ns: u64,
        bytes: &[u8],
    ) -> Result<(), TapError>;
    /// Makes what was taken durable (called every [`FLUSH_EVERY`] and at the end).
    fn flush(&mut self) -> Result<(), TapError>;
}

/// How following a set ended.
pub(crate) struct Followed {
    /// Samples missed per service of `chosen` (gaps in a publisher's `seq`).
    pub lost: Vec<(String, u64)>,
}

/// Attaches to `instance` and hands every sample of `chosen` to `out` until
/// Ctrl-C, SIGTERM, `seconds` (wall time) or the set's end. With `hold`, it
/// publishes the newest tick taken on [`topics::RECORDER_PROGRESS`] after
/// every wake-up that took one.
#[allow(clippy::disallowed_methods)] // arrival times and flushing are wall-clock
pub(crate) fn follow(
    instance: &Instance,
    chosen: &[String],
    seconds: Option<f64>,
    out: &mut dyn Out,
    hold: bool,
) -> Result<Followed, TapError> {
    let services = select(chosen)?;
    let (mut node, mut taps) = attach(instance, chosen)?;
    let mut progress = if hold {
        Some(node.publisher(&topics::RECORDER_PROGRESS)?)
    } else {
        None
    };
    let mut newest: Option<u64> = None;
    let mut told: Option<u64> = None;
    let start = Instant::now();
    let mut flushed = start;
    let mut watch = SetWatch::new(instance, start);
    let mut gaps = Gaps::default();
    let mut set_gone = false;
    let names: Vec<&'static str> = services.iter().map(|s| s.name()).collect();
    // Takes what has arrived; the newest tick taken.
    let mut drain = |out: &mut dyn Out, now: Instant| {
        let arrival = now.saturating_duration_since(start).as_nanos() as u64;
        let mut newest = None;
        for (i, t) in taps.iter_mut().enumerate() {
            t.drain(&mut |s| {
                let h = s.head();
                gaps.saw(i, h.pid, h.seq);
                newest = newest.max(Some(h.tick));
                out.take(i, names[i], arrival, s.bytes())
            })?;
        }
        Ok::<_, TapError>(newest)
    };
    node.run(|wake| -> Result<Flow, TapError> {
        newest = newest.max(drain(out, wake.now)?);
        if let Some(p) = progress.as_mut()
            && newest > told
        {
            let mut beat = pico_ipc_types::Heartbeat::default();
            beat.header.tick = newest.unwrap_or(0);
            p.publish(beat)?;
            told = newest;
        }
        if wake.now.saturating_duration_since(flushed) >= FLUSH_EVERY {
            out.flush()?;
            flushed = wake.now;
        }
        if seconds.is_some_and(|s| wake.now.saturating_duration_since(start).as_secs_f64() >= s) {
            return Ok(Flow::Stop);
        }
        if watch.gone(wake.now) {
            set_gone = true;
            return Ok(Flow::Stop);
        }
        Ok(Flow::WaitAtMost(FLUSH_EVERY))
    })?;
    // Whatever arrived while stopping.
    let _ = drain(out, Instant::now())?;
    out.flush()?;
    if set_gone {
        tracing::info!(instance = instance.name(), "the set stopped; the tap ends");
    }
    Ok(Followed {
        lost: names
            .iter()
            .zip(gaps.lost.iter().chain(std::iter::repeat(&0)))
            .filter(|(_, n)| **n > 0)
            .map(|(s, n)| (s.to_string(), *n))
            .collect(),
    })
}

/// A write that fails (a full disk) is a runtime error, not bad input.
fn io_err(file: &Path) -> impl Fn(std::io::Error) -> TapError + '_ {
    move |e| {
        TapError::Io(std::io::Error::new(
            e.kind(),
            format!("cannot write {}: {e}", file.display()),
        ))
    }
}

struct Picorec<'a> {
    writer: Writer<BufWriter<std::fs::File>>,
    file: &'a Path,
}

impl Out for Picorec<'_> {
    fn take(
        &mut self,
        index: usize,
        _: &str,
        arrival_ns: u64,
        bytes: &[u8],
    ) -> Result<(), TapError> {
        self.writer
            .record(index as u16, arrival_ns, bytes)
            .map_err(io_err(self.file))
    }
    fn flush(&mut self) -> Result<(), TapError> {
        self.writer.flush().map_err(io_err(self.file))
    }
}

/// Whether `path` names an MCAP file (by its extension).
pub fn is_mcap(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
}

/// Records until stopped (Ctrl-C, SIGTERM, `seconds`, or the set ending):
/// a `.picorec` recording, or MCAP when the file's name ends in `.mcap`.
#[allow(clippy::disallowed_methods)] // the header notes the wall-clock start
pub fn record(instance: Option<&str>, req: &RecordRequest) -> Result<RecordSummary, TapError> {
    let instance = pico_supervisor::client::pick_instance(instance)?;
    let chosen = select(&req.services)?;
    let about = pico_supervisor::about::About::read(&instance);
    let scenario = req
        .scenario
        .as_deref()
        .map(pico_supervisor::run::abs)
        .or_else(|| about.as_ref()?.scenario.clone());
    let seed = req.seed.or_else(|| about.as_ref()?.seed);
    let file = create(&req.file)?;
    if is_mcap(&req.file) {
        let meta = super::mcap::Meta {
            instance: instance.name().to_owned(),
            scenario: scenario.as_ref().map(|p| p.display().to_string()),
            seed,
            set: about.map(|a| a.set),
        };
        let mut out = super::mcap::McapOut::new(file, &req.file, meta)?;
        let followed = follow(
            &instance,
            &req.services,
            req.seconds,
            &mut out,
            req.hold_lockstep,
        )?;
        let records = out.samples();
        out.close()?;
        return Ok(RecordSummary {
            records,
            bytes: std::fs::metadata(&req.file).map_or(0, |m| m.len()),
            lost: followed.lost,
        });
    }
    let header = RecordingHeader {
        endian: native_endian().into(),
        instance: instance.name().to_owned(),
        started_unix_s: std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs()),
        scenario: scenario.map(|p| p.display().to_string()),
        seed,
        services: chosen.iter().map(|s| s.entry()).collect(),
    };
    let writer =
        Writer::new(BufWriter::with_capacity(1 << 20, file), &header).map_err(io_err(&req.file))?;
    let mut out = Picorec {
        writer,
        file: &req.file,
    };
    let followed = follow(
        &instance,
        &req.services,
        req.seconds,
        &mut out,
        req.hold_lockstep,
    )?;
    Ok(RecordSummary {
        records: out.writer.records(),
        bytes: out.writer.bytes(),
        lost: followed.lost,
    })
}

/// Creates `path` for writing; an existing file is never overwritten.
pub(crate) fn create(path: &Path) -> Result<std::fs::File, TapError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| TapError::BadInput(format!("cannot create {}: {e}", dir.display())))?;
    }
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)
        .map_err(|e| {
            TapError::BadInput(if e.kind() == std::io::ErrorKind::AlreadyExists {
                format!(
                    "{} exists; a recording never overwrites a file: remove it or choose another name",
                    path.display()
                )
            } else {
                format!("cannot create {}: {e}", path.display())
            })
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_count_missing_sequence_numbers_per_publisher() {
        let mut g = Gaps::default();
        for seq in [1, 2, 5, 6] {
            g.saw(0, 10, seq);
        }
        // A second publisher (a restart) starts its own sequence.
        for seq in [1, 2, 3] {
            g.saw(0, 11, seq);
        }
        g.saw(2, 10, 7);
        assert_eq!(g.lost, vec![2, 0, 0]);
    }
}
