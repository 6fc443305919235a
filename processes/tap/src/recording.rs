//! The recording file (`.picorec`): what `pico tap record` writes and
//! `pico tap replay` reads.
//!
//! ```text
//! "PICOREC\n"                      8 bytes, the magic
//! version                          u32 LE (1)
//! header length H                  u32 LE
//! header                           H bytes of JSON (see [`RecordingHeader`])
//! header CRC                       u32 LE, CRC-32 of the header bytes
//! then records, each:
//!   service index                  u16 LE, into the header's `services`
//!   reserved                       u16 (0)
//!   payload length L               u32 LE (the service's sample size)
//!   arrival                        u64 LE, ns since the recording started
//!   payload                        L bytes, the sample as it was in shared memory
//!   CRC                            u32 LE, CRC-32 of the 16 bytes above and the payload
//! ```
//!
//! Payloads are the samples' native byte images (every sample type proves at
//! compile time that it has no padding); the header names each service's
//! type and size and the byte order, so a reader refuses a file whose layout
//! it does not share. A file cut short (a crash, a full disk) reads up to its
//! last whole record and says where it was cut; a record that fails its CRC or
//! does not fit the header is an error naming the record and its byte offset.

use serde::{Deserialize, Serialize};
use std::io::{BufRead, Read, Write};
use std::path::{Path, PathBuf};

/// The first 8 bytes of every recording.
pub const MAGIC: &[u8; 8] = b"PICOREC\n";
/// The format version this build writes and reads.
pub const VERSION: u32 = 1;
const RECORD_HEAD: usize = 16;
/// The largest header a reader accepts (a guard against reading garbage as a length).
const MAX_HEADER: u32 = 1 << 20;

/// One recorded service: its name, sample type and sample size.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServiceEntry {
    /// The service name, e.g. `sensors/scan`.
    pub name: String,
    /// The sample's type name in the contract, e.g. `pico.v1.RawScan`.
    #[serde(rename = "type")]
    pub type_name: String,
    /// The sample's size in bytes.
    pub size: u32,
}

/// The JSON header of a recording.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordingHeader {
    /// The byte order of the payloads: `little` or `big`.
    pub endian: String,
    /// The instance recorded.
    pub instance: String,
    /// When the recording started, Unix seconds.
    pub started_unix_s: u64,
    /// The scenario the instance ran, when the recorder was told (`pico run
    /// --record` tells it); replay takes the map from it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scenario: Option<String>,
    /// That scenario's seed, when known (a generated world depends on it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// The recorded services; a record names one by its index here.
    pub services: Vec<ServiceEntry>,
}

/// This machine's byte order, as the header spells it.
pub fn native_endian() -> &'static str {
    if cfg!(target_endian = "little") {
        "little"
    } else {
        "big"
    }
}

/// What is wrong with a recording.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The file cannot be opened, read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The file does not start like a recording.
    #[error("{}: not a pico recording (it does not start with \"PICOREC\\n\")", path.display())]
    NotARecording {
        /// The file.
        path: PathBuf,
    },
    /// A format version this build cannot read.
    #[error("{}: recording format version {found}; this pico reads version {VERSION}", path.display())]
    Version {
        /// The file.
        path: PathBuf,
        /// The version in the file.
        found: u32,
    },
    /// The header is damaged or does not match this build's contract.
    #[error("{}: header: {detail}", path.display())]
    Header {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        detail: String,
    },
    /// A record is damaged: the file is corrupt from here on.
    #[error("{}: record {index} at byte {offset}: {detail}", path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// The record's number (0 = the first).
        index: u64,
        /// Its byte offset in the file.
        offset: u64,
        /// What is wrong.
        detail: String,
    },
}

impl RecordingError {
    fn io(path: &Path, source: std::io::Error) -> Self {
        Self::Io {
            path: path.to_owned(),
            source,
        }
    }
}

fn crc(parts: &[&[u8]]) -> u32 {
    let mut h = crc32fast::Hasher::new();
    for p in parts {
        h.update(p);
    }
    h.finalize()
}

/// Writes a recording: the header at creation, then one record per sample.
/// Writes are buffered; [`Writer::flush`] pushes them to the file.
pub struct Writer<W: Write> {
    out: W,
    sizes: Vec<u32>,
    records: u64,
    bytes: u64,
}

impl<W: Write> Writer<W> {
    /// Starts a recording on `out` with `header`.
    pub fn new(mut out: W, header: &RecordingHeader) -> std::io::Result<Self> {
        let json = serde_json::to_vec(header).map_err(std::io::Error::other)?;
        out.write_all(MAGIC)?;
        out.write_all(&VERSION.to_le_bytes())?;
        out.write_all(&(json.len() as u32).to_le_bytes())?;
        out.write_all(&json)?;
        out.write_all(&crc(&[&json]).to_le_bytes())?;
        Ok(Self {
            out,
            sizes: header.services.iter().map(|s| s.size).collect(),
            records: 0,
            bytes: (MAGIC.len() + 12 + json.len()) as u64,
        })
    }

    /// Appends one sample of service `index`, arrived `arrival_ns` after the start.
    pub fn record(&mut self, index: u16, arrival_ns: u64, payload: &[u8]) -> std::io::Result<()> {
        let expected = self.sizes.get(usize::from(index)).copied();
        if expected != Some(payload.len() as u32) {
            return Err(std::io::Error::other(format!(
                "service {index}: a {} byte sample does not match the header ({expected:?})",
                payload.len()
            )));
        }
        let mut head = [0u8; RECORD_HEAD];
        head[0..2].copy_from_slice(&index.to_le_bytes());
        head[4..8].copy_from_slice(&(payload.len() as u32).to_le_bytes());
        head[8..16].copy_from_slice(&arrival_ns.to_le_bytes());
        self.out.write_all(&head)?;
        self.out.write_all(payload)?;
        self.out.write_all(&crc(&[&head, payload]).to_le_bytes())?;
        self.records += 1;
        self.bytes += (RECORD_HEAD + payload.len() + 4) as u64;
        Ok(())
    }

    /// Pushes buffered records to the file.
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }

    /// Records written so far.
    pub fn records(&self) -> u64 {
        self.records
    }

    /// Bytes written so far, header included.
    pub fn bytes(&self) -> u64 {
        self.bytes
    }
}

/// One record read back.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Record {
    /// The service's index in the header.
    pub service: u16,
    /// Arrival, ns since the recording started.
    pub arrival_ns: u64,
    /// The sample's bytes.
    pub payload: Vec<u8>,
}

/// Reads a recording record by record.
pub struct Reader<R: BufRead> {
    input: R,
    path: PathBuf,
    header: RecordingHeader,
    offset: u64,
    index: u64,
    last: u64,
    truncated: Option<u64>,
    failed: bool,
}

fn read_full<R: Read>(input: &mut R, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match input.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

impl Reader<std::io::BufReader<std::fs::File>> {
    /// Opens the recording at `path` and reads its header.
    pub fn open(path: &Path) -> Result<Self, RecordingError> {
        use std::os::unix::fs::OpenOptionsExt;
        // O_NONBLOCK: a FIFO with no writer is refused at once, not waited on.
        let file = std::fs::OpenOptions::new()
            .read(true)
            .custom_flags(libc::O_NONBLOCK)
            .open(path)
            .map_err(|e| RecordingError::io(path, e))?;
        let regular = file
            .metadata()
            .map_err(|e| RecordingError::io(path, e))?
            .is_file();
        if !regular {
            return Err(RecordingError::io(
                path,
                std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    "not a regular file (a FIFO, device or directory is not read)",
                ),
            ));
        }
        Self::new(std::io::BufReader::with_capacity(1 << 16, file), path)
    }
}

impl<R: BufRead> Reader<R> {
    /// Reads the header from `input`; `path` names the file in errors.
    pub fn new(mut input: R, path: &Path) -> Result<Self, RecordingError> {
        let path = path.to_owned();
        let header_err = |detail: String| RecordingError::Header {
            path: path.clone(),
            detail,
        };
        let mut start = [0u8; 16];
        let n = read_full(&mut input, &mut start).map_err(|e| RecordingError::io(&path, e))?;
        if n < MAGIC.len() || &start[..8] != MAGIC {
            return Err(RecordingError::NotARecording { path });
        }
        if n < start.len() {
            return Err(header_err(format!(
                "the file ends after {n} bytes, inside the header"
            )));
        }
        let version = u32::from_le_bytes([start[8], start[9], start[10], start[11]]);
        if version != VERSION {
            return Err(RecordingError::Version {
                path,
                found: version,
            });
        }
        let len = u32::from_le_bytes([start[12], start[13], start[14], start[15]]);
        if len > MAX_HEADER {
            return Err(header_err(format!(
                "a {len} byte header is implausible (at most {MAX_HEADER})"
            )));
        }
        let mut json = vec![0u8; len as usize + 4];
        let got = read_full(&mut input, &mut json).map_err(|e| RecordingError::io(&path, e))?;
        if got < json.len() {
            return Err(header_err("the file ends inside the header".into()));
        }
        let (json, sum) = json.split_at(len as usize);
        if crc(&[json]).to_le_bytes() != sum {
            return Err(header_err("CRC mismatch: the header is corrupt".into()));
        }
        let header: RecordingHeader =
            serde_json::from_slice(json).map_err(|e| header_err(e.to_string()))?;
        if header.endian != native_endian() {
            return Err(header_err(format!(
                "payloads are {}-endian; this machine is {}-endian",
                header.endian,
                native_endian()
            )));
        }
        if header.services.len() > usize::from(u16::MAX) {
            return Err(header_err("more services than a record can name".into()));
        }
        Ok(Self {
            input,
            path,
            header,
            offset: 16 + u64::from(len) + 4,
            index: 0,
            last: 0,
            truncated: None,
            failed: false,
        })
    }

    /// The header.
    pub fn header(&self) -> &RecordingHeader {
        &self.header
    }

    /// After the last record: the byte offset where the file was cut inside a
    /// record, if it was.
    pub fn truncated_at(&self) -> Option<u64> {
        self.truncated
    }

    /// Records read so far.
    pub fn records(&self) -> u64 {
        self.index
    }

    /// The byte offset of the record read last.
    pub fn last_offset(&self) -> u64 {
        self.last
    }

    fn corrupt(&mut self, detail: String) -> RecordingError {
        self.failed = true;
        RecordingError::Corrupt {
            path: self.path.clone(),
            index: self.index,
            offset: self.offset,
            detail,
        }
    }

    /// The next record; `None` at the end of the file or at a cut-off last
    /// record (see [`Reader::truncated_at`]); an error at a damaged record,
    /// after which the reader yields nothing more.
    pub fn next_record(&mut self) -> Option<Result<Record, RecordingError>> {
        if self.failed || self.truncated.is_some() {
            return None;
        }
        let mut head = [0u8; RECORD_HEAD];
        let n = match read_full(&mut self.input, &mut head) {
            Ok(n) => n,
            Err(e) => {
                self.failed = true;
                return Some(Err(RecordingError::io(&self.path, e)));
            }
        };
        if n == 0 {
            return None;
        }
        if n < RECORD_HEAD {
            self.truncated = Some(self.offset);
            return None;
        }
        let service = u16::from_le_bytes([head[0], head[1]]);
        let len = u32::from_le_bytes([head[4], head[5], head[6], head[7]]);
        let Some(entry) = self.header.services.get(usize::from(service)) else {
            let n = self.header.services.len();
            return Some(Err(self.corrupt(format!(
                "service index {service}, but the header lists {n} services"
            ))));
        };
        if len != entry.size {
            let (name, size) = (entry.name.clone(), entry.size);
            return Some(Err(self.corrupt(format!(
                "{len} payload bytes for {name}, whose samples are {size} bytes"
            ))));
        }
        let mut body = vec![0u8; len as usize + 4];
        match read_full(&mut self.input, &mut body) {
            Ok(got) if got < body.len() => {
                self.truncated = Some(self.offset);
                return None;
            }
            Ok(_) => {}
            Err(e) => {
                self.failed = true;
                return Some(Err(RecordingError::io(&self.path, e)));
            }
        }
        let sum = body.split_off(len as usize);
        if crc(&[&head, &body]).to_le_bytes()[..] != sum[..] {
            return Some(Err(self.corrupt("CRC mismatch".into())));
        }
        self.index += 1;
        self.last = self.offset;
        self.offset += (RECORD_HEAD + body.len() + 4) as u64;
        Some(Ok(Record {
            service,
            arrival_ns: u64::from_le_bytes([
                head[8], head[9], head[10], head[11], head[12], head[13], head[14], head[15],
            ]),
            payload: body,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header() -> RecordingHeader {
        RecordingHeader {
            endian: native_endian().into(),
            instance: "t".into(),
            started_unix_s: 1,
            scenario: None,
            seed: None,
            services: vec![
                ServiceEntry {
                    name: "a".into(),
                    type_name: "pico.v1.A".into(),
                    size: 4,
                },
                ServiceEntry {
                    name: "b".into(),
                    type_name: "pico.v1.B".into(),
                    size: 8,
                },
            ],
        }
    }

    fn file(records: &[(u16, &[u8])]) -> Vec<u8> {
        let mut w = Writer::new(Vec::new(), &header()).unwrap_or_else(|e| panic!("{e}"));
        for (i, (s, p)) in records.iter().enumerate() {
            w.record(*s, i as u64 * 10, p)
                .unwrap_or_else(|e| panic!("{e}"));
        }
        let bytes = w.bytes();
        assert_eq!(bytes as usize, w.out.len());
        w.out
    }

    fn read_all(bytes: &[u8]) -> (Vec<Record>, Option<RecordingError>, Option<u64>) {
        let mut r = match Reader::new(bytes, Path::new("x.picorec")) {
            Ok(r) => r,
            Err(e) => return (Vec::new(), Some(e), None),
        };
        let mut out = Vec::new();
        while let Some(rec) = r.next_record() {
            match rec {
                Ok(rec) => out.push(rec),
                Err(e) => return (out, Some(e), r.truncated_at()),
            }
        }
        (out, None, r.truncated_at())
    }

    const RECORDS: &[(u16, &[u8])] = &[(0, b"abcd"), (1, b"12345678"), (0, b"wxyz")];

    #[test]
    fn round_trips() {
        let (recs, err, cut) = read_all(&file(RECORDS));
        assert!(err.is_none() && cut.is_none());
        assert_eq!(recs.len(), 3);
        assert_eq!(recs[1].service, 1);
        assert_eq!(recs[1].payload, b"12345678");
        assert_eq!(recs[2].arrival_ns, 20);
    }

    #[test]
    fn a_file_cut_anywhere_reads_up_to_its_last_whole_record() {
        let full = file(RECORDS);
        let header_len = full.len() - 3 * RECORD_HEAD - 3 * 4 - 16;
        for cut in header_len..full.len() {
            let (recs, err, at) = read_all(&full[..cut]);
            assert!(err.is_none(), "cut at {cut}: {err:?}");
            let whole = [header_len, header_len + 24, header_len + 52, full.len()]
                .iter()
                .filter(|&&end| end <= cut)
                .count()
                - 1;
            assert_eq!(recs.len(), whole, "cut at {cut}");
            assert_eq!(at.is_some(), !matches!(cut - header_len, 0 | 24 | 52));
        }
        // Cut inside the header: an error, never a panic.
        for cut in 0..header_len {
            let (_, err, _) = read_all(&full[..cut]);
            assert!(err.is_some(), "cut at {cut}");
        }
    }

    #[test]
    fn a_flipped_byte_is_an_error_at_its_record() {
        let full = file(RECORDS);
        let header_len = full.len() - 3 * RECORD_HEAD - 3 * 4 - 16;
        for at in 0..full.len() {
            let mut bad = full.clone();
            bad[at] ^= 0x40;
            let (recs, err, _) = read_all(&bad);
            let err = err.unwrap_or_else(|| panic!("flipping byte {at} went unnoticed"));
            if at >= header_len {
                let index = [24usize, 52, 76]
                    .iter()
                    .position(|&end| at - header_len < end)
                    .unwrap_or(3);
                assert_eq!(recs.len(), index, "byte {at}");
                let text = err.to_string();
                assert!(
                    text.starts_with(&format!("x.picorec: record {index} at byte ")),
                    "{text}"
                );
            }
        }
    }

    #[test]
    fn other_files_and_versions_are_refused_by_name() {
        let (_, err, _) = read_all(b"{\"not\": \"a recording\"}");
        assert!(matches!(err, Some(RecordingError::NotARecording { .. })));
        let mut v2 = file(RECORDS);
        v2[8] = 2;
        let (_, err, _) = read_all(&v2);
        assert!(err.is_some_and(|e| {
            e.to_string()
                .contains("version 2; this pico reads version 1")
        }));
    }

    #[test]
    fn a_sample_of_the_wrong_size_is_not_written() {
        let mut w = Writer::new(Vec::new(), &header()).unwrap_or_else(|e| panic!("{e}"));
        assert!(w.record(0, 0, b"toolong").is_err());
        assert!(w.record(7, 0, b"abcd").is_err());
        assert_eq!(w.records(), 0);
    }
}
