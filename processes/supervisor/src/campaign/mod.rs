//! `pico campaign`: many runs of one scenario with different seeds, in
//! parallel instances, each a real `pico run` (the whole set under its own
//! supervisor, lockstep). One JSON line per run is appended to the results
//! file as it finishes, so an interrupted campaign keeps what it did and
//! `--resume` finishes it; the picture of every failed run is kept. Every line
//! names the build that ran it and the scenario and flags it ran with, so that
//! shards run elsewhere ([`slurm`]) are merged only when they belong together
//! ([`merge`]).

pub mod merge;
pub mod slurm;
pub mod stage;

use pico_world::report::Report;
use std::collections::BTreeSet;
use std::io::Write;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// What to run.
#[derive(Debug, Clone)]
pub struct CampaignRequest {
    /// The scenario file.
    pub scenario: PathBuf,
    /// How many runs (seeds `seed`, `seed + 1`, …).
    pub runs: u64,
    /// Runs at a time.
    pub jobs: usize,
    /// The first seed.
    pub seed: u64,
    /// The results file (JSON lines).
    pub out: PathBuf,
    /// Finish an interrupted campaign: skip the seeds `out` already has.
    pub resume: bool,
    /// Only this slice: run i (0-based) belongs to shard `i % k + 1` of `k`.
    pub shard: Option<(u64, u64)>,
    /// Extra `pico run` arguments (`--localiser`, `--chaos`, `--set`, …).
    pub run_args: Vec<String>,
    /// The `pico` binary.
    pub pico: PathBuf,
    /// The config folder.
    pub config_dir: PathBuf,
}

mod line;
pub use line::{RunLine, RunOutcome};

/// The build of the binaries in `bin_dir`: pico's version and a CRC-32 of
/// every `pico` and `pico-*` executable there (name and contents), so that two
/// builds of one version differ.
pub fn build_id(bin_dir: &Path) -> Result<String, CampaignError> {
    use std::io::Read;
    let io = |path: &Path| {
        let path = path.to_owned();
        move |source| CampaignError::Io { path, source }
    };
    let names = stage::binaries(bin_dir).map_err(io(bin_dir))?;
    let mut crc = crc32fast::Hasher::new();
    let mut buf = vec![0u8; 1 << 16];
    for path in &names {
        crc.update(path.file_name().map_or(&[][..], |n| n.as_encoded_bytes()));
        let mut f = std::fs::File::open(path).map_err(io(path))?;
        loop {
            let n = f.read(&mut buf).map_err(io(path))?;
            if n == 0 {
                break;
            }
            crc.update(&buf[..n]);
        }
    }
    Ok(format!(
        "{}+{:08x}",
        env!("CARGO_PKG_VERSION"),
        crc.finalize()
    ))
}

/// What a run's line says it ran: the scenario's file name and the `pico run`
/// flags, a file given as a flag by its name only (so a staged copy matches).
pub fn flags(scenario: &Path, run_args: &[String]) -> String {
    let name = |p: &str| {
        Path::new(p)
            .file_name()
            .map_or(p.to_owned(), |n| n.to_string_lossy().into_owned())
    };
    let mut words = vec![name(&scenario.to_string_lossy())];
    let mut file_next = false;
    for a in run_args {
        words.push(if file_next { name(a) } else { a.clone() });
        file_next = a == "--pointmap";
    }
    words.join(" ")
}

/// Why a campaign could not run.
#[derive(Debug, thiserror::Error)]
pub enum CampaignError {
    /// The results file is unreadable or holds a bad line.
    #[error("{}: line {line}: {why}", path.display())]
    BadResults {
        /// The file.
        path: PathBuf,
        /// The line number (1-based).
        line: usize,
        /// What is wrong.
        why: String,
    },
    /// Another campaign holds the results file.
    #[error("{}: another campaign is writing it", path.display())]
    Busy {
        /// The file.
        path: PathBuf,
    },
    /// Writing the results failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        #[source]
        source: std::io::Error,
    },
}

/// The seeds a campaign (or its shard) runs.
pub fn seeds(first: u64, runs: u64, shard: Option<(u64, u64)>) -> Vec<u64> {
    (0..runs)
        .filter(|i| shard.is_none_or(|(k, of)| i % of == k - 1))
        .map(|i| first + i)
        .collect()
}

/// The longest results file read: about three million runs' lines.
pub const MAX_RESULTS_BYTES: u64 = 1 << 30;

/// Reads a results file; a missing file is empty. A last line cut off
/// mid-write (no newline at its end, not JSON) is left out: the run it would
/// have recorded had not finished writing, and runs again on `--resume`.
pub fn read_results(path: &Path) -> Result<Vec<RunLine>, CampaignError> {
    Ok(read_mended(path)?.0)
}

/// The lines of a results file and the byte length of its whole lines (less
/// than the file's when its last line was cut off).
fn read_mended(path: &Path) -> Result<(Vec<RunLine>, u64), CampaignError> {
    let text = match pico_world::read_text(path, MAX_RESULTS_BYTES) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok((Vec::new(), 0)),
        Err(source) => {
            return Err(CampaignError::Io {
                path: path.to_owned(),
                source,
            });
        }
    };
    let mut out = Vec::new();
    let mut whole = 0u64;
    for (i, line) in text.split_inclusive('\n').enumerate() {
        let cut_off = !line.ends_with('\n');
        if line.trim().is_empty() {
            whole += line.len() as u64;
            continue;
        }
        match serde_json::from_str(line) {
            Ok(l) => out.push(l),
            Err(_) if cut_off => {
                tracing::warn!(
                    "{}: line {} was cut off mid-write; left out",
                    path.display(),
                    i + 1
                );
                break;
            }
            Err(e) => {
                return Err(CampaignError::BadResults {
                    path: path.to_owned(),
                    line: i + 1,
                    why: e.to_string(),
                });
            }
        }
        whole += line.len() as u64;
    }
    Ok((out, whole))
}

/// Each seed's first line only (a seed run twice, by a rerun shard say,
/// counts once), in the order given.
pub fn once_per_seed(lines: Vec<RunLine>) -> Vec<RunLine> {
    let mut seen = BTreeSet::new();
    lines.into_iter().filter(|l| seen.insert(l.seed)).collect()
}

/// Runs one seed: `pico run` in its own instance; its report becomes the line.
fn run_one(req: &CampaignRequest, dir: &Path, seed: u64) -> RunLine {
    let report = dir.join(format!("seed{seed}.json"));
    let picture = dir.join(format!("seed{seed}.svg"));
    let log = dir.join(format!("seed{seed}.log"));
    let instance = format!("campaign-{}-{seed}", std::process::id());
    let log_file = match std::fs::File::create(&log) {
        Ok(f) => f,
        Err(e) => return RunLine::error(seed, format!("cannot create {}: {e}", log.display())),
    };
    let err_file = match log_file.try_clone() {
        Ok(f) => f,
        Err(e) => return RunLine::error(seed, format!("{}: {e}", log.display())),
    };
    let status = Command::new(&req.pico)
        .arg("--config-dir")
        .arg(&req.config_dir)
        .arg("run")
        .arg(&req.scenario)
        .args(["--seed", &seed.to_string(), "--instance", &instance])
        // Runs side by side share the cores: a spinning stage would take
        // turns with another run's work (BENCHMARKS.md).
        .args(["--spin-us", "0"])
        .arg("--report")
        .arg(&report)
        .arg("--picture")
        .arg(&picture)
        .args(&req.run_args)
        .stdin(Stdio::null())
        .stdout(log_file)
        .stderr(err_file)
        .status();
    if let Err(e) = status {
        return RunLine::error(seed, format!("cannot start {}: {e}", req.pico.display()));
    }
    let text = match std::fs::read_to_string(&report) {
        Ok(t) => t,
        Err(_) => return RunLine::error(seed, format!("no report; see {}", log.display())),
    };
    let r: Report = match serde_json::from_str(&text) {
        Ok(r) => r,
        Err(e) => return RunLine::error(seed, format!("{}: not a report: {e}", report.display())),
    };
    let ok = r.met_the_mission();
    let kept = if ok {
        let _ = std::fs::remove_file(&picture);
        None
    } else {
        Some(picture.display().to_string())
    };
    RunLine::from_report(seed, &r, kept)
}

/// Runs the campaign, appending each run's line to `req.out`; returns every
/// line of the campaign (resumed ones included), by seed.
pub fn run(req: &CampaignRequest) -> Result<Vec<RunLine>, CampaignError> {
    let io = |path: &Path| {
        let path = path.to_owned();
        move |source| CampaignError::Io {
            path: path.clone(),
            source,
        }
    };
    let wanted = seeds(req.seed, req.runs, req.shard);
    let build = build_id(req.pico.parent().unwrap_or(Path::new(".")))?;
    let flags = flags(&req.scenario, &req.run_args);
    if let Some(parent) = req.out.parent() {
        std::fs::create_dir_all(parent).map_err(io(parent))?;
    }
    let dir = req.out.with_extension("runs");
    std::fs::create_dir_all(&dir).map_err(io(&dir))?;
    let file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .custom_flags(libc::O_NOFOLLOW | libc::O_CLOEXEC)
        .open(&req.out)
        .map_err(io(&req.out))?;
    lock(&file, &req.out)?;
    let (done, whole) = if req.resume {
        read_mended(&req.out)?
    } else {
        (Vec::new(), 0)
    };
    // Resuming mends a cut-off last line; a fresh campaign starts empty.
    file.set_len(whole).map_err(io(&req.out))?;
    let done = once_per_seed(done);
    let have: BTreeSet<u64> = done.iter().map(|l| l.seed).collect();
    let todo: Vec<u64> = wanted
        .iter()
        .copied()
        .filter(|s| !have.contains(s))
        .collect();
    let results = Mutex::new((file, Vec::<RunLine>::new()));
    let next = AtomicUsize::new(0);
    let total = todo.len();
    let write_err: Mutex<Option<CampaignError>> = Mutex::new(None);
    progress(0, total, &[]);
    std::thread::scope(|scope| {
        for _ in 0..req.jobs.max(1).min(total.max(1)) {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&seed) = todo.get(i) else { break };
                    let line = RunLine {
                        build: Some(build.clone()),
                        flags: Some(flags.clone()),
                        ..run_one(req, &dir, seed)
                    };
                    let Ok(mut guard) = results.lock() else { break };
                    let (file, lines) = &mut *guard;
                    let text = serde_json::to_string(&line).unwrap_or_default();
                    if let Err(source) = writeln!(file, "{text}").and_then(|()| file.flush()) {
                        if let Ok(mut w) = write_err.lock() {
                            *w = Some(CampaignError::Io {
                                path: req.out.clone(),
                                source,
                            });
                        }
                        break;
                    }
                    lines.push(line);
                    progress(lines.len(), total, lines);
                }
            });
        }
    });
    if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        let _ = writeln!(std::io::stderr());
    }
    if let Some(e) = write_err.into_inner().ok().flatten() {
        return Err(e);
    }
    let mut all = done;
    if let Ok((_, lines)) = results.into_inner() {
        all.extend(lines);
    }
    let wanted: BTreeSet<u64> = wanted.into_iter().collect();
    all.retain(|l| wanted.contains(&l.seed));
    all.sort_by_key(|l| l.seed);
    Ok(all)
}

/// Holds an exclusive lock on the results file while the campaign writes it:
/// a second campaign on the same file is refused instead of interleaving.
fn lock(file: &std::fs::File, path: &Path) -> Result<(), CampaignError> {
    use std::os::fd::AsRawFd;
    // SAFETY: flock(2) on a descriptor this function borrows; it touches no memory.
    let r = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
    if r == 0 {
        return Ok(());
    }
    let e = std::io::Error::last_os_error();
    if e.kind() == std::io::ErrorKind::WouldBlock {
        return Err(CampaignError::Busy {
            path: path.to_owned(),
        });
    }
    Err(CampaignError::Io {
        path: path.to_owned(),
        source: e,
    })
}

/// The progress of the campaign on stderr: a bar redrawn in place on a
/// terminal; into a file or a pipe, one plain line per run (no `\r`).
fn progress(done: usize, total: usize, lines: &[RunLine]) {
    let ok = lines.iter().filter(|l| l.met_the_mission()).count();
    let mut err = std::io::stderr();
    let counts = format!("{done}/{total} runs, {ok} succeeded, {} not", done - ok);
    if std::io::IsTerminal::is_terminal(&err) {
        let width = 30;
        let filled = (done * width).checked_div(total).unwrap_or(width);
        let _ = write!(
            err,
            "\r[{}{}] {counts}",
            "#".repeat(filled),
            " ".repeat(width - filled),
        );
    } else if done > 0 {
        let _ = writeln!(err, "{counts}");
    }
    let _ = err.flush();
}

/// The Wilson score interval of `k` successes in `n` at 95 %.
pub fn wilson(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (k, n, z) = (k as f64, n as f64, 1.96);
    let p = k / n;
    let d = 1.0 + z * z / n;
    let c = (p + z * z / (2.0 * n)) / d;
    let h = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / d;
    ((c - h).max(0.0), (c + h).min(1.0))
}

/// The summary table of a campaign's lines.
pub fn summary(name: &str, lines: &[RunLine]) -> String {
    use std::fmt::Write as _;
    let n = lines.len();
    let ok: Vec<&RunLine> = lines.iter().filter(|l| l.met_the_mission()).collect();
    let (lo, hi) = wilson(ok.len(), n);
    let stalls = lines
        .iter()
        .filter(|l| l.max_standstill_s > pico_world::MAX_STANDSTILL_S)
        .count();
    let mut times: Vec<f64> = ok.iter().map(|l| l.sim_time_s).collect();
    times.sort_by(f64::total_cmp);
    let rms: Vec<f64> = lines.iter().filter_map(|l| l.localisation_rms_m).collect();
    let all_rms = (rms.iter().map(|r| r * r).sum::<f64>() / rms.len().max(1) as f64).sqrt();
    let worst = lines
        .iter()
        .filter_map(|l| l.localisation_max_m)
        .fold(0.0, f64::max);
    let mut s = String::new();
    let _ = writeln!(s, "campaign {name}: {n} runs");
    let _ = writeln!(s, "| figure | value |");
    let _ = writeln!(s, "|---|---|");
    let _ = writeln!(
        s,
        "| success (done, no bump, never still > 30 s) | {}/{n} = {:.1} % (95 % Wilson interval {:.1}–{:.1} %) |",
        ok.len(),
        100.0 * ok.len() as f64 / n.max(1) as f64,
        100.0 * lo,
        100.0 * hi
    );
    let _ = writeln!(
        s,
        "| bumps | {} in {} runs |",
        lines.iter().map(|l| l.bumps).sum::<u64>(),
        lines.iter().filter(|l| l.bumps > 0).count()
    );
    let _ = writeln!(s, "| standstills over 30 s | {stalls} |");
    if let Some(last) = times.last() {
        let _ = writeln!(
            s,
            "| sim time of the successes | median {:.1} s, max {last:.1} s |",
            times[times.len() / 2]
        );
    }
    if !rms.is_empty() {
        let _ = writeln!(
            s,
            "| localisation error | RMS {all_rms:.3} m over the runs, worst moment {worst:.3} m |"
        );
    }
    let _ = writeln!(
        s,
        "| restarts, swaps, chaos actions | {}, {}, {} |",
        lines.iter().map(|l| l.restarts).sum::<u64>(),
        lines.iter().map(|l| l.swaps).sum::<u64>(),
        lines.iter().map(|l| l.chaos).sum::<u64>()
    );
    for l in lines.iter().filter(|l| !l.met_the_mission()) {
        let _ = writeln!(
            s,
            "seed {}: {} ({}), bumps {}{}",
            l.seed,
            l.outcome,
            l.reason,
            l.bumps,
            l.picture
                .as_deref()
                .map(|p| format!(", picture {p}"))
                .unwrap_or_default()
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_seeds() {
        let all = seeds(1, 10, None);
        let a = seeds(1, 10, Some((1, 3)));
        let b = seeds(1, 10, Some((2, 3)));
        let c = seeds(1, 10, Some((3, 3)));
        let mut joined: Vec<u64> = a.iter().chain(&b).chain(&c).copied().collect();
        joined.sort_unstable();
        assert_eq!(joined, all);
        assert_eq!(a, vec![1, 4, 7, 10]);
    }

    #[test]
    fn the_interval_is_wilson_s_not_agresti_coull_s() {
        // Wilson: 95/100 → 88.82–97.85 %; Agresti–Coull would give 88.5–98.1 %.
        let (lo, hi) = wilson(95, 100);
        assert!(
            (lo - 0.888_248).abs() < 1e-5 && (hi - 0.978_457).abs() < 1e-5,
            "{lo} {hi}"
        );
        // 100/100: Wilson's lower bound is 96.30 % (Agresti–Coull: 95.55 %).
        let (lo, hi) = wilson(100, 100);
        assert!(
            (lo - 0.963_005).abs() < 1e-5 && (hi - 1.0).abs() < 1e-9,
            "{lo} {hi}"
        );
        assert_eq!(wilson(0, 0), (0.0, 1.0));
    }

    #[test]
    fn a_run_with_a_bump_or_a_long_standstill_is_not_a_success() {
        let line = |seed, bumps, still| RunLine {
            seed,
            outcome: RunOutcome::Success,
            bumps,
            max_standstill_s: still,
            ..RunLine::default()
        };
        let lines = [
            line(1, 0, 2.0),
            line(2, 1, 2.0),
            line(3, 0, 31.0),
            line(4, 0, 30.0),
        ];
        let s = summary("t", &lines);
        assert!(s.contains("| 2/4 = 50.0 %"), "{s}");
        assert!(
            s.contains("seed 2:") && s.contains("seed 3:") && !s.contains("seed 1:"),
            "{s}"
        );
    }

    #[test]
    fn a_bad_results_line_is_reported_with_its_number() {
        let dir = std::env::temp_dir().join(format!("pico-campaign-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bad.jsonl");
        // A good first line, so that the bad second one is the one found.
        let good = serde_json::to_string(&RunLine {
            seed: 1,
            outcome: RunOutcome::Success,
            ..RunLine::default()
        })
        .unwrap();
        std::fs::write(&path, format!("{good}\n")).unwrap();
        assert_eq!(read_results(&path).unwrap().len(), 1, "the good line reads");
        std::fs::write(&path, format!("{good}\nnot json\n")).unwrap();
        let e = read_results(&path).unwrap_err().to_string();
        assert!(e.contains("line 2"), "{e}");
    }
}
