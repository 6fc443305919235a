//! Where a Slurm campaign stands: each task's state as `squeue` (or
//! `sacct`) tells it, the runs its shard holds, and the status as text.

use super::{Manifest, SlurmError, installed, load, shard_file};
use crate::campaign::{RunLine, seeds};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

/// A task's state as Slurm tells it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TaskState {
    /// The array job the task last ran in.
    pub job: String,
    /// `PENDING`, `RUNNING`, `COMPLETED`, `CANCELLED`, `FAILED`, `TIMEOUT`, …
    /// (`UNKNOWN` when Slurm no longer knows the job).
    pub state: String,
    /// Slurm's reason (`None`, `Resources`, `TimeLimit`, …).
    pub reason: String,
}

impl TaskState {
    /// Queued or running: its shard may still grow.
    pub fn active(&self) -> bool {
        matches!(
            self.state.as_str(),
            "PENDING"
                | "RUNNING"
                | "CONFIGURING"
                | "COMPLETING"
                | "SUSPENDED"
                | "REQUEUED"
                | "REQUEUE_HOLD"
                | "REQUEUE_FED"
                | "RESIZING"
                | "SIGNALING"
                | "STAGE_OUT"
                | "STOPPED"
        )
    }

    /// Ended without finishing its shard's runs as asked.
    pub fn failed(&self) -> bool {
        !self.active() && self.state != "COMPLETED"
    }
}

/// Each task's state, from its latest submission.
pub fn states(m: &Manifest) -> Result<BTreeMap<u64, TaskState>, SlurmError> {
    installed("squeue")?;
    let mut out = BTreeMap::new();
    for sub in &m.submissions {
        let known = query(&sub.job)?;
        for &task in &sub.tasks {
            let (state, reason) = known.get(&task).cloned().unwrap_or_else(|| {
                (
                    "UNKNOWN".into(),
                    format!("Slurm no longer knows job {}", sub.job),
                )
            });
            out.insert(
                task,
                TaskState {
                    job: sub.job.clone(),
                    state,
                    reason,
                },
            );
        }
    }
    Ok(out)
}

/// The state and reason of each task of array job `job`: `squeue` while the
/// controller remembers the job, else `sacct` where accounting runs.
fn query(job: &str) -> Result<BTreeMap<u64, (String, String)>, SlurmError> {
    let squeue = Command::new("squeue")
        .args(["-h", "-r", "-t", "all", "-j", job, "-o", "%F|%K|%T|%r"])
        .output()
        .map_err(|e| SlurmError::Slurm {
            command: "squeue".into(),
            why: e.to_string(),
        })?;
    let mut out = parse_rows(&String::from_utf8_lossy(&squeue.stdout), job);
    if out.is_empty() {
        // sacct's job ids are `JOB_TASK`.
        if let Ok(sacct) = Command::new("sacct")
            .args(["-n", "-P", "-X", "-j", job, "--format=JobID,State,Reason"])
            .output()
            && sacct.status.success()
        {
            let rows: String = String::from_utf8_lossy(&sacct.stdout)
                .lines()
                .filter_map(|l| {
                    let (id, rest) = l.split_once('|')?;
                    let (array, task) = id.split_once('_')?;
                    Some(format!("{array}|{task}|{rest}\n"))
                })
                .collect();
            out = parse_rows(&rows, job);
        }
    }
    Ok(out)
}

/// Rows `ARRAY|TASK|STATE|REASON` of `job`; a state's words after the first
/// (`CANCELLED by 0`) are dropped.
pub(super) fn parse_rows(text: &str, job: &str) -> BTreeMap<u64, (String, String)> {
    text.lines()
        .filter_map(|l| {
            let mut f = l.split('|');
            let (array, task, state) = (f.next()?, f.next()?, f.next()?);
            let reason = f.next().unwrap_or("None");
            if array.trim() != job {
                return None;
            }
            let state = state.split_whitespace().next()?.trim_end_matches('+');
            Some((
                task.trim().parse().ok()?,
                (state.to_owned(), reason.trim().to_owned()),
            ))
        })
        .collect()
}

/// Where a Slurm campaign stands: each task's state and runs, and the runs
/// finished so far.
#[derive(Debug, Clone)]
pub struct Status {
    /// The manifest.
    pub manifest: Manifest,
    /// Per task: its state, runs done, runs it has.
    pub tasks: BTreeMap<u64, (TaskState, usize, usize)>,
    /// The finished runs, once per seed, by seed.
    pub lines: Vec<RunLine>,
}

impl Status {
    /// Reads the folder and asks Slurm.
    pub fn of(folder: &Path) -> Result<Self, SlurmError> {
        let manifest = load(folder)?;
        let states = states(&manifest)?;
        let mut lines = Vec::new();
        let mut tasks = BTreeMap::new();
        for t in 1..=manifest.tasks {
            let want = seeds(manifest.seed, manifest.runs, Some((t, manifest.tasks))).len();
            let have = crate::campaign::once_per_seed(crate::campaign::read_results(&shard_file(
                folder, t,
            ))?);
            let state = states.get(&t).cloned().unwrap_or(TaskState {
                job: String::new(),
                state: "UNKNOWN".into(),
                reason: "never submitted".into(),
            });
            tasks.insert(t, (state, have.len().min(want), want));
            lines.extend(have);
        }
        let mut lines = crate::campaign::once_per_seed(lines);
        lines.sort_by_key(|l| l.seed);
        Ok(Self {
            manifest,
            tasks,
            lines,
        })
    }

    /// Whether a task is still queued or running.
    pub fn active(&self) -> bool {
        self.tasks.values().any(|(s, _, _)| s.active())
    }

    /// The tasks that ended without their runs: failed, timed out, cancelled.
    pub fn failed(&self) -> Vec<u64> {
        self.tasks
            .iter()
            .filter(|(_, (s, done, want))| s.failed() || (!s.active() && done < want))
            .map(|(&t, _)| t)
            .collect()
    }

    /// The status as text: the campaign, a bar, each task, then the summary
    /// of the runs finished so far.
    pub fn render(&self, folder: &Path) -> String {
        use std::fmt::Write as _;
        let m = &self.manifest;
        let jobs: Vec<&str> = m.submissions.iter().map(|s| s.job.as_str()).collect();
        let mut s = format!(
            "campaign {} on Slurm: {} runs from seed {} in {} tasks (job {})\n",
            m.name,
            m.runs,
            m.seed,
            m.tasks,
            jobs.join(", then ")
        );
        let done = self.lines.len();
        let ok = self.lines.iter().filter(|l| l.met_the_mission()).count();
        let width = 30;
        let filled = (done * width).checked_div(m.runs as usize).unwrap_or(width);
        let _ = writeln!(
            s,
            "[{}{}] {done}/{} runs, {ok} succeeded, {} not",
            "#".repeat(filled.min(width)),
            " ".repeat(width - filled.min(width)),
            m.runs,
            done - ok
        );
        for (t, (state, done, want)) in &self.tasks {
            let _ = write!(
                s,
                "task {t} (job {}_{t}): {}, {done}/{want} runs",
                state.job, state.state
            );
            if state.active() && state.state == "PENDING" {
                let _ = write!(s, " (waiting: {})", state.reason);
            } else if state.failed() {
                let _ = write!(s, "; Slurm's reason: {}", state.reason);
            }
            if !state.active() && done < want {
                let _ = write!(
                    s,
                    "; `pico campaign resume {}` runs the other {}",
                    folder.display(),
                    want - done
                );
            }
            s.push('\n');
        }
        if done > 0 {
            s.push_str(&crate::campaign::summary(&m.name, &self.lines));
        }
        s
    }
}
