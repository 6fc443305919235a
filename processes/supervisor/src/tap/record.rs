//! `pico tap record FILE [SERVICE…]`: every sample of the chosen services,
//! with its arrival time, into one recording (see [`super::recording`]).

use super::recording::{RecordingHeader, Writer, native_endian};
use super::{SetWatch, TapError, attach, select};
use pico_harness::Flow;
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

/// Records until stopped (Ctrl-C, SIGTERM, `seconds`, or the set ending).
#[allow(clippy::disallowed_methods)] // arrival times and flushing are wall-clock
pub fn record(instance: Option<&str>, req: &RecordRequest) -> Result<RecordSummary, TapError> {
    let instance = crate::client::pick_instance(instance)?;
    let chosen = select(&req.services)?;
    let file = create(&req.file)?;
    let header = RecordingHeader {
        endian: native_endian().into(),
        instance: instance.name().to_owned(),
        started_unix_s: std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs()),
        scenario: req
            .scenario
            .as_deref()
            .map(crate::run::abs)
            .or_else(|| crate::about::About::read(&instance)?.scenario)
            .map(|p| p.display().to_string()),
        services: chosen.iter().map(|s| s.entry()).collect(),
    };
    // A write that fails (a full disk) is a runtime error, not bad input.
    let io_err = |e: std::io::Error| {
        TapError::Io(std::io::Error::new(
            e.kind(),
            format!("cannot write {}: {e}", req.file.display()),
        ))
    };
    let mut writer =
        Writer::new(BufWriter::with_capacity(1 << 20, file), &header).map_err(io_err)?;
    let (mut node, mut taps) = attach(&instance, &req.services)?;
    let start = Instant::now();
    let mut flushed = start;
    let mut watch = SetWatch::new(&instance, start);
    let mut gaps = Gaps::default();
    let mut set_gone = false;
    let mut drain = |writer: &mut Writer<BufWriter<std::fs::File>>, now: Instant| {
        let arrival = now.saturating_duration_since(start).as_nanos() as u64;
        for (i, t) in taps.iter_mut().enumerate() {
            t.drain(&mut |s| {
                let h = s.head();
                gaps.saw(i, h.pid, h.seq);
                writer.record(i as u16, arrival, s.bytes()).map_err(io_err)
            })?;
        }
        Ok::<_, TapError>(())
    };
    node.run(|wake| -> Result<Flow, TapError> {
        drain(&mut writer, wake.now)?;
        if wake.now.saturating_duration_since(flushed) >= FLUSH_EVERY {
            writer.flush().map_err(io_err)?;
            flushed = wake.now;
        }
        if req
            .seconds
            .is_some_and(|s| wake.now.saturating_duration_since(start).as_secs_f64() >= s)
        {
            return Ok(Flow::Stop);
        }
        if watch.gone(wake.now) {
            set_gone = true;
            return Ok(Flow::Stop);
        }
        Ok(Flow::WaitAtMost(FLUSH_EVERY))
    })?;
    // Whatever arrived while stopping.
    drain(&mut writer, Instant::now())?;
    writer.flush().map_err(io_err)?;
    if set_gone {
        tracing::info!(
            instance = instance.name(),
            "the set stopped; recording ends"
        );
    }
    Ok(RecordSummary {
        records: writer.records(),
        bytes: writer.bytes(),
        lost: chosen
            .iter()
            .zip(gaps.lost.iter().chain(std::iter::repeat(&0)))
            .filter(|(_, n)| **n > 0)
            .map(|(s, n)| (s.name().to_owned(), *n))
            .collect(),
    })
}

/// Creates `path` for writing; an existing file is never overwritten.
fn create(path: &Path) -> Result<std::fs::File, TapError> {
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
