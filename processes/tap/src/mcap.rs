//! MCAP output: `pico tap export REC.picorec --mcap OUT.mcap`, and
//! `pico tap record OUT.mcap` / `pico run … --record OUT.mcap` live. The
//! channels are [`super::channels`]'s, written by the `foxglove` crate's MCAP
//! writer with zstd chunks; the scenario, its seed, the set and the instance
//! go into a `pico` metadata record. `.picorec` stays the replay format.

use super::TapError;
use super::channels::Channels;
use super::record::Out;
use super::recording::Reader;
use foxglove::{Context, McapCompression, McapWriteOptions, McapWriterHandle};
use pico_world::Scenario;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use std::sync::Arc;

/// What an MCAP file notes about the run it holds.
#[derive(Debug, Clone, Default)]
pub struct Meta {
    /// The instance recorded.
    pub instance: String,
    /// The scenario file the set ran, if known.
    pub scenario: Option<String>,
    /// Its seed, if known.
    pub seed: Option<u64>,
    /// The process set, if known.
    pub set: Option<String>,
}

impl Meta {
    fn record(&self) -> BTreeMap<String, String> {
        let mut m = BTreeMap::from([("instance".to_owned(), self.instance.clone())]);
        let mut put = |k: &str, v: Option<String>| {
            if let Some(v) = v {
                m.insert(k.to_owned(), v);
            }
        };
        put("scenario", self.scenario.clone());
        put("seed", self.seed.map(|s| s.to_string()));
        put("set", self.set.clone());
        m
    }

    /// The scenario, loaded for its map, doors and obstacles (`None`, with a
    /// warning, when it cannot be: the file then just lacks the map).
    fn world(&self) -> Option<Scenario> {
        let path = self.scenario.as_deref()?;
        Scenario::load(Path::new(path), self.seed)
            .inspect_err(|e| tracing::warn!("no map in the MCAP file: {e}"))
            .ok()
    }
}

/// An MCAP file being written from samples.
pub struct McapOut {
    ctx: Arc<Context>,
    channels: Channels,
    writer: Option<McapWriterHandle<BufWriter<File>>>,
    samples: u64,
    path: std::path::PathBuf,
}

impl McapOut {
    /// Starts writing MCAP into `file` (just created at `path`).
    pub fn new(file: File, path: &Path, meta: Meta) -> Result<Self, TapError> {
        let ctx = Context::new();
        let options = McapWriteOptions::new().compression(Some(McapCompression::Zstd));
        let writer = ctx
            .mcap_writer_with_options(options)
            .create(BufWriter::with_capacity(1 << 20, file))
            .map_err(|e| write_err(path, e))?;
        writer
            .write_metadata("pico", meta.record())
            .map_err(|e| write_err(path, e))?;
        let channels = Channels::new(&ctx, meta.world().as_ref());
        Ok(Self {
            ctx,
            channels,
            writer: Some(writer),
            samples: 0,
            path: path.to_owned(),
        })
    }

    /// Samples taken so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Messages written so far, per channel topic.
    pub fn counts(&self) -> &BTreeMap<String, u64> {
        self.channels.counts()
    }

    /// Finishes the file (its summary and index).
    pub fn close(mut self) -> Result<(), TapError> {
        if let Some(w) = self.writer.take() {
            w.close().map_err(|e| write_err(&self.path, e))?;
        }
        drop(self.ctx);
        Ok(())
    }
}

impl Out for McapOut {
    fn take(&mut self, _: usize, service: &str, _: u64, bytes: &[u8]) -> Result<(), TapError> {
        self.samples += 1;
        self.channels.take(service, bytes);
        Ok(())
    }
    fn flush(&mut self) -> Result<(), TapError> {
        match &self.writer {
            Some(w) => w.flush().map_err(|e| write_err(&self.path, e)),
            None => Ok(()),
        }
    }
}

fn write_err(path: &Path, e: foxglove::FoxgloveError) -> TapError {
    TapError::Io(std::io::Error::other(format!(
        "cannot write {}: {e}",
        path.display()
    )))
}

/// An export flushes its file every this many samples.
const FLUSH_EVERY: u64 = 256;

/// What an export wrote.
#[derive(Debug, Clone, Default)]
pub struct Exported {
    /// Samples read from the recording.
    pub samples: u64,
    /// Messages written, per channel topic.
    pub messages: BTreeMap<String, u64>,
    /// The MCAP file's size.
    pub bytes: u64,
    /// Where the recording was cut short, if it was.
    pub truncated_at: Option<u64>,
}

/// Writes the recording `input` as MCAP into `output`, which must not exist.
/// The whole recording is checked first: a damaged one is refused (exit 2,
/// the record named) before `output` is created.
pub fn export(input: &Path, output: &Path) -> Result<Exported, TapError> {
    let info = super::replay::info(input)?;
    let file = super::record::create(output)?;
    let mut reader = Reader::open(input)?;
    let names: Vec<String> = reader
        .header()
        .services
        .iter()
        .map(|s| s.name.clone())
        .collect();
    let meta = Meta {
        instance: info.instance.clone(),
        scenario: info.scenario.clone(),
        seed: info.seed,
        set: None,
    };
    // A failed export leaves no partial file, and stops at the first
    // failed write (flushed every FLUSH_EVERY samples, so that a full disk
    // is noticed after a few warnings, not one per message).
    let written = (|| {
        let mut out = McapOut::new(file, output, meta)?;
        while let Some(r) = reader.next_record() {
            let r = r?;
            let name = &names[usize::from(r.service)];
            out.take(usize::from(r.service), name, r.arrival_ns, &r.payload)?;
            if out.samples() % FLUSH_EVERY == 0 {
                out.flush()?;
            }
        }
        let done = (out.samples(), out.counts().clone());
        out.close()?;
        Ok(done)
    })();
    let (samples, messages) = match written {
        Ok(done) => done,
        Err(e) => {
            let _ = std::fs::remove_file(output);
            return Err(e);
        }
    };
    Ok(Exported {
        samples,
        messages,
        bytes: std::fs::metadata(output).map_or(0, |m| m.len()),
        truncated_at: info.truncated_at,
    })
}
