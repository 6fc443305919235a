//! `pico tap replay FILE` and `pico tap info FILE`: a recording read back.
//!
//! Replay runs a process set (default `replay`: perception, detection and the
//! localiser) in a fresh instance whose robot base is the recording
//! (`pico tap play`), and reports whether the set's outputs equal the
//! recorded ones — the seed team's way of testing feature recognition on
//! laser data recorded on the robot.

use super::TapError;
use super::contract_services;
use super::play::PlayReport;
use super::recording::Reader;
use pico_harness::{ClockMode, Instance};
use pico_ipc_types::topics::roles;
use pico_ipc_types::{LocaliserStatus, Pose, localiser_name, topics};
use pico_supervisor::about::About;
use pico_supervisor::launch::{LaunchBuilder, abs};
use pico_supervisor::supervise::{Launch, StopCause, supervise};
use std::path::{Path, PathBuf};

/// A recording's contents, read through to the end.
#[derive(Debug, Clone, Default)]
pub struct Info {
    /// Samples per service, in the header's order.
    pub counts: Vec<(String, String, u64)>,
    /// The first and last tick of `sensors/scan`.
    pub ticks: Option<(u64, u64)>,
    /// Wall time from the first to the last record.
    pub seconds: f64,
    /// The instance recorded.
    pub instance: String,
    /// The scenario noted in the header.
    pub scenario: Option<String>,
    /// Its seed, when noted.
    pub seed: Option<u64>,
    /// The localiser variant of the first tracking pose.
    pub localiser: Option<&'static str>,
    /// Where the file was cut short, if it was.
    pub truncated_at: Option<u64>,
    /// Whole records read.
    pub records: u64,
}

/// Reads `path` through, checking every record (CRC, size, and that it holds a
/// valid sample of its service); an error names the first bad record.
pub fn info(path: &Path) -> Result<Info, TapError> {
    let mut reader = Reader::open(path)?;
    let kinds = contract_services(&reader, path)?;
    let mut counts = vec![0u64; kinds.len()];
    let scan = kinds.iter().position(|s| s.name() == topics::SCAN.name);
    let pose = kinds.iter().position(|s| s.name() == topics::POSE.name);
    let mut out = Info {
        instance: reader.header().instance.clone(),
        scenario: reader.header().scenario.clone(),
        seed: reader.header().seed,
        ..Default::default()
    };
    let (mut first, mut last) = (None::<u64>, 0u64);
    while let Some(r) = reader.next_record() {
        let r = r?;
        let i = usize::from(r.service);
        let sample = kinds[i].decode(&r.payload).map_err(|detail| {
            super::recording::RecordingError::Corrupt {
                path: path.to_owned(),
                index: reader.records() - 1,
                offset: reader.last_offset(),
                detail: format!("not a valid {} sample: {detail}", kinds[i].name()),
            }
        })?;
        counts[i] += 1;
        first.get_or_insert(r.arrival_ns);
        last = r.arrival_ns;
        let tick = sample.head().tick;
        if Some(i) == scan {
            out.ticks = Some(
                out.ticks
                    .map_or((tick, tick), |(a, b)| (a.min(tick), b.max(tick))),
            );
        }
        if Some(i) == pose && out.localiser.is_none() {
            let p = <Pose as zerocopy::FromBytes>::read_from_bytes(&r.payload).ok();
            if let Some(p) = p.filter(|p| p.status() == Ok(LocaliserStatus::Tracking)) {
                out.localiser = Some(localiser_name(p.localiser_id)).filter(|n| *n != "unknown");
            }
        }
    }
    out.seconds = first.map_or(0.0, |f| (last - f) as f64 * 1e-9);
    out.truncated_at = reader.truncated_at();
    out.records = reader.records();
    out.counts = kinds
        .iter()
        .zip(counts)
        .map(|(s, n)| (s.name().to_owned(), s.type_name().to_owned(), n))
        .collect();
    Ok(out)
}

/// The notice for a recording cut short.
pub fn truncation_notice(path: &Path, info: &Info) -> Option<String> {
    info.truncated_at.map(|at| {
        format!(
            "{}: the file ends inside record {} (byte {at}); read up to its last whole record",
            path.display(),
            info.records
        )
    })
}

impl std::fmt::Display for Info {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "instance `{}`, {} records over {:.1} s",
            self.instance, self.records, self.seconds
        )?;
        if let Some(s) = &self.scenario {
            writeln!(f, "scenario {s}")?;
        }
        if let Some((a, b)) = self.ticks {
            writeln!(f, "ticks {a}..={b}")?;
        }
        if let Some(l) = self.localiser {
            writeln!(f, "localiser {l}")?;
        }
        writeln!(f, "{:<22} {:<26} {:>9}", "service", "type", "samples")?;
        for (name, ty, n) in &self.counts {
            writeln!(f, "{name:<22} {ty:<26} {n:>9}")?;
        }
        Ok(())
    }
}

/// What `pico tap replay` was asked.
#[derive(Debug, Clone)]
pub struct ReplayRequest {
    /// The recording.
    pub file: PathBuf,
    /// Real time at this multiple of the recorded pace (lockstep when `None`).
    pub speed: Option<f64>,
    /// The fresh instance's name (default `replay-<pid>`).
    pub instance: Option<String>,
    /// The process set (default `replay`).
    pub set: Option<String>,
    /// The localiser variant (default: the one the recording's poses name).
    pub localiser: Option<String>,
    /// The map (default: the recorded scenario's).
    pub map: Option<PathBuf>,
    /// Where to write the comparison (default `out/replay/<file stem>.json`).
    pub report: Option<PathBuf>,
    /// Where `config/` is.
    pub config_dir: PathBuf,
    /// Where the binaries are.
    pub bin_dir: PathBuf,
}

/// What a replay found.
#[derive(Debug)]
pub struct ReplayResult {
    /// The comparison.
    pub report: PlayReport,
    /// The recording read up front.
    pub info: Info,
    /// Where the comparison was written.
    pub report_path: PathBuf,
    /// Whether the set's samples equalled the recorded ones, on every live
    /// service the recording holds.
    pub equal: bool,
}

/// Replays `req.file` through a set and compares.
pub fn replay(req: &ReplayRequest) -> Result<ReplayResult, TapError> {
    let bad = TapError::BadInput;
    if req.speed.is_some_and(|s| !(s.is_finite() && s > 0.0)) {
        return Err(bad("--speed: expected a positive number".into()));
    }
    let info = info(&req.file)?;
    if let Some(n) = truncation_notice(&req.file, &info) {
        tracing::warn!("{n}");
    }
    let set_name = req.set.clone().unwrap_or_else(|| "replay".into());
    let mut builder =
        LaunchBuilder::new(&set_name, &req.config_dir).map_err(|e| bad(e.to_string()))?;
    if !builder.set().workers.iter().any(|w| w.base) {
        return Err(bad(format!(
            "set `{}` has no base worker to replay the recording",
            builder.set().name
        )));
    }
    let map = match (&req.map, &info.scenario) {
        (Some(m), _) => Some(abs(m)),
        (None, Some(s)) => pico_world::Scenario::load(Path::new(s), None)
            .map_err(|e| bad(format!("the recorded scenario: {e}; pass --map")))?
            .map_path
            .map(|m| abs(&m)),
        (None, None) => None,
    };
    if let Some(m) = &map {
        builder.file("map", m);
    }
    let variant = req.localiser.as_deref().or(info.localiser);
    if let Some(v) = variant
        && builder.set().has(roles::LOCALISER)
    {
        builder.localiser(v).map_err(|e| bad(e.to_string()))?;
    }
    *builder.about_mut() = About {
        set: builder.set().name.clone(),
        scenario: info.scenario.as_ref().map(PathBuf::from),
        map: map.clone(),
        seed: info.seed,
    };
    let instance_name = req
        .instance
        .clone()
        .unwrap_or_else(|| format!("replay-{}", std::process::id()));
    Instance::new(&instance_name).map_err(|e| bad(e.to_string()))?;
    let clock = if req.speed.is_some() {
        ClockMode::Realtime
    } else {
        ClockMode::Lockstep
    };
    let mut launch = Launch {
        print_mission: false,
        worker_log: Some("warn".into()),
        watch_standstill: false,
        ..builder
            .build(&instance_name, clock, &req.bin_dir)
            .map_err(|e| {
                bad(if map.is_none() {
                    format!("{e}: the recording does not name its scenario; pass --map FILE")
                } else {
                    e.to_string()
                })
            })?
    };
    let stem = req
        .file
        .file_stem()
        .map_or("recording".into(), |s| s.to_string_lossy().into_owned());
    let report_path = abs(&req
        .report
        .clone()
        .unwrap_or_else(|| PathBuf::from("out/replay").join(format!("{stem}.json"))));
    if let Some(dir) = report_path.parent() {
        std::fs::create_dir_all(dir)
            .map_err(|e| bad(format!("cannot create {}: {e}", dir.display())))?;
    }
    let play_report = report_path.with_extension("play.json");
    let _ = std::fs::remove_file(&play_report);
    let mut base_args = vec![
        abs(&req.file).display().to_string(),
        "--report".into(),
        play_report.display().to_string(),
    ];
    if let Some(s) = req.speed {
        base_args.extend(["--speed".into(), s.to_string()]);
    }
    pico_supervisor::say!(
        "pico tap replay: {} ({} records{}) through set `{}` in instance `{}`, {}",
        req.file.display(),
        info.records,
        info.ticks
            .map_or(String::new(), |(a, b)| format!(", ticks {a}..={b}")),
        launch.set.name,
        instance_name,
        req.speed
            .map_or("lockstep".to_owned(), |s| format!("real time × {s}"))
    );
    launch.base_args = base_args;
    let outcome = supervise(&launch).map_err(|e| TapError::Replay(e.to_string()))?;
    if !matches!(outcome.cause, StopCause::BaseFinished) {
        return Err(TapError::Replay(format!(
            "the replay did not finish: {:?}",
            outcome.cause
        )));
    }
    let text = std::fs::read_to_string(&play_report)
        .map_err(|e| TapError::Replay(format!("the replay wrote no report ({e})")))?;
    let _ = std::fs::remove_file(&play_report);
    let report: PlayReport = serde_json::from_str(&text)
        .map_err(|e| TapError::Replay(format!("the replay's report: {e}")))?;
    std::fs::write(&report_path, text)?;
    // Only what the recording holds can be compared.
    let equal = report
        .compared
        .values()
        .all(|c| c.different == 0 && c.missing == 0);
    Ok(ReplayResult {
        report,
        info,
        report_path,
        equal,
    })
}

impl std::fmt::Display for PlayReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{} ticks replayed, {} late, {} partial (not compared)",
            self.ticks, self.late_ticks, self.partial_ticks
        )?;
        writeln!(
            f,
            "{:<22} {:>9} {:>9} {:>9} {:>9} {:>9} {:>10}  first difference",
            "service", "recorded", "replayed", "equal", "different", "missing", "unrecorded"
        )?;
        for (name, c) in &self.compared {
            writeln!(
                f,
                "{name:<22} {:>9} {:>9} {:>9} {:>9} {:>9} {:>10}  {}",
                c.recorded,
                c.replayed,
                c.equal,
                c.different,
                c.missing,
                c.unrecorded,
                c.first_difference_tick
                    .map_or("-".to_owned(), |t| format!("tick {t}"))
            )?;
        }
        Ok(())
    }
}
