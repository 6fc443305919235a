//! A campaign on a Slurm cluster: one array job whose task I of K runs shard
//! I/K of the campaign (`pico campaign … --shard I/K --resume`) into its own
//! results file. Everything lives in one folder beside the campaign's results
//! file (`<out>.slurm/`): the job script, what was submitted
//! (`campaign.json`), the shard files and Slurm's logs. Status, resume and
//! merge read that folder; the cluster is asked through `squeue` (and `sacct`
//! where accounting keeps what `squeue` has forgotten).

use super::{CampaignError, CampaignRequest, build_id, seeds};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::process::Command;

mod status;
pub use status::{Status, TaskState, states};

/// The manifest's file name in the folder.
const MANIFEST: &str = "campaign.json";
/// The job script's file name in the folder.
const SCRIPT: &str = "job.sh";
/// Runs per task when `--tasks` is not given: a few minutes of a core each.
pub const RUNS_PER_TASK: u64 = 200;

/// How to submit: what `sbatch` is told besides the array.
#[derive(Debug, Clone, Default)]
pub struct SlurmOptions {
    /// Tasks in the array (default: [`default_tasks`]).
    pub tasks: Option<u64>,
    /// `--partition`.
    pub partition: Option<String>,
    /// `--time` (Slurm's formats: `MM`, `HH:MM:SS`, `D-HH`).
    pub time: Option<String>,
    /// `--cpus-per-task`: each task runs this many runs at a time.
    pub cpus_per_task: u32,
    /// `--account`.
    pub account: Option<String>,
    /// More `sbatch` options, each passed as given (`--qos=high`).
    pub extra: Vec<String>,
    /// Copy the binaries, the configuration and the inputs here first and
    /// run them from here (a folder every node sees).
    pub stage: Option<PathBuf>,
}

/// What was submitted: the campaign, how each task runs it, and every
/// submission's Slurm job.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The scenario's name.
    pub name: String,
    /// The scenario file the tasks read.
    pub scenario: PathBuf,
    /// Runs in the campaign.
    pub runs: u64,
    /// The first seed.
    pub seed: u64,
    /// Tasks in the array.
    pub tasks: u64,
    /// The campaign's flags (`--localiser`, `--chaos`, …), as each task gets them.
    pub run_args: Vec<String>,
    /// The `pico` binary the tasks run.
    pub pico: PathBuf,
    /// The configuration folder the tasks read.
    pub config_dir: PathBuf,
    /// The build of the tasks' binaries ([`build_id`]).
    pub build: String,
    /// Where a merge writes the campaign's results file by default.
    pub out: PathBuf,
    /// Every submission, the first one and each resume.
    pub submissions: Vec<Submission>,
}

/// One `sbatch` of the array.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Submission {
    /// The Slurm job id of the array.
    pub job: String,
    /// The array's task ids (1-based shard numbers).
    pub tasks: Vec<u64>,
}

/// Why a Slurm campaign cannot go on.
#[derive(Debug, thiserror::Error)]
pub enum SlurmError {
    /// `sbatch` or `squeue` is not on PATH.
    #[error(
        "Slurm is not installed here (no `{0}` on PATH); `--slurm` submits to a Slurm cluster (scripts/system-deps --slurm installs one for a single node)"
    )]
    NotInstalled(&'static str),
    /// A Slurm command failed.
    #[error("`{command}` failed: {why}")]
    Slurm {
        /// The command.
        command: String,
        /// What it said.
        why: String,
    },
    /// The folder is not a campaign's, or is one already.
    #[error("{}: {why}", path.display())]
    Folder {
        /// The folder.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
    /// A task is still queued or running.
    #[error(
        "task {task} (job {job}) is still {state}: wait for it (`pico campaign status --wait`) or `scancel {job}`"
    )]
    Busy {
        /// The task.
        task: u64,
        /// Its job id.
        job: String,
        /// Its Slurm state.
        state: String,
    },
    /// Reading or writing the folder failed.
    #[error(transparent)]
    Campaign(#[from] CampaignError),
}

impl SlurmError {
    /// Whether the error is the user's input (exit status 2).
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            Self::NotInstalled(_) | Self::Folder { .. } | Self::Busy { .. }
        )
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> SlurmError + '_ {
    move |source| {
        SlurmError::Campaign(CampaignError::Io {
            path: path.to_owned(),
            source,
        })
    }
}

/// The folder of the campaign whose results file is `out`: `<out>.slurm`.
pub fn folder_for(out: &Path) -> PathBuf {
    let mut name = out.as_os_str().to_owned();
    name.push(".slurm");
    PathBuf::from(name)
}

/// The tasks a campaign of `runs` gets by default: one per
/// [`RUNS_PER_TASK`] runs, at least one.
pub fn default_tasks(runs: u64) -> u64 {
    runs.div_ceil(RUNS_PER_TASK).max(1)
}

/// Fails when `command` is not on PATH (checked before anything is written).
pub fn installed(command: &'static str) -> Result<(), SlurmError> {
    let found = std::env::var_os("PATH").is_some_and(|paths| {
        std::env::split_paths(&paths).any(|d| {
            let p = d.join(command);
            std::fs::metadata(&p).is_ok_and(|m| {
                use std::os::unix::fs::PermissionsExt;
                m.is_file() && m.permissions().mode() & 0o111 != 0
            })
        })
    });
    if found {
        Ok(())
    } else {
        Err(SlurmError::NotInstalled(command))
    }
}

/// The shard file of task `task` in `folder`.
pub fn shard_file(folder: &Path, task: u64) -> PathBuf {
    folder.join(format!("shard-{task}.jsonl"))
}

/// Writes the folder for `req` (its job script and manifest) and submits the
/// array with `sbatch`; returns the manifest.
pub fn submit(req: &CampaignRequest, opts: &SlurmOptions) -> Result<Manifest, SlurmError> {
    installed("sbatch")?;
    installed("squeue")?;
    let folder = std::path::absolute(folder_for(&req.out)).map_err(io(&req.out))?;
    if folder.join(MANIFEST).exists() {
        return Err(SlurmError::Folder {
            path: folder,
            why: "already holds a campaign: watch it with `pico campaign status`, finish it with `pico campaign resume`, or remove the folder".into(),
        });
    }
    let tasks = opts.tasks.unwrap_or_else(|| default_tasks(req.runs));
    if tasks == 0 || tasks > req.runs {
        return Err(SlurmError::Folder {
            path: folder,
            why: format!("--tasks {tasks}: expected 1 to --runs ({})", req.runs),
        });
    }
    std::fs::create_dir_all(&folder).map_err(io(&folder))?;
    let staged = match &opts.stage {
        Some(dir) => super::stage::stage(req, dir)?,
        None => req.clone(),
    };
    let manifest = Manifest {
        name: req
            .scenario
            .file_stem()
            .map_or("campaign".into(), |s| s.to_string_lossy().into_owned()),
        scenario: staged.scenario.clone(),
        runs: req.runs,
        seed: req.seed,
        tasks,
        run_args: staged.run_args.clone(),
        build: build_id(staged.pico.parent().unwrap_or(Path::new(".")))?,
        pico: staged.pico.clone(),
        config_dir: staged.config_dir.clone(),
        out: std::path::absolute(&req.out).map_err(io(&req.out))?,
        submissions: Vec::new(),
    };
    let script = folder.join(SCRIPT);
    write_new(&script, &job_script(&manifest, &folder, opts), 0o700)?;
    let all: Vec<u64> = (1..=tasks).collect();
    save(&folder, &manifest)?;
    let job = sbatch(&folder, &all)?;
    let mut manifest = manifest;
    manifest.submissions.push(Submission { job, tasks: all });
    save(&folder, &manifest)?;
    Ok(manifest)
}

/// The array job's script: every option as an `#SBATCH` line, so that it can
/// be resubmitted by hand (`sbatch --array=2 job.sh`).
fn job_script(m: &Manifest, folder: &Path, opts: &SlurmOptions) -> String {
    let q = |p: &Path| quote(&p.to_string_lossy());
    let mut s = format!(
        "#!/bin/sh\n# pico campaign {}: {} runs from seed {} in {} tasks (written by `pico campaign --slurm`).\n",
        m.name, m.runs, m.seed, m.tasks
    );
    let mut option = |o: String| s.push_str(&format!("#SBATCH {o}\n"));
    option(format!("--job-name=pico-{}", m.name));
    option(format!(
        "--output={}",
        folder.join("slurm-%A_%a.out").display()
    ));
    option(format!("--cpus-per-task={}", opts.cpus_per_task.max(1)));
    for (flag, v) in [
        ("--partition", &opts.partition),
        ("--time", &opts.time),
        ("--account", &opts.account),
    ] {
        if let Some(v) = v {
            option(format!("{flag}={v}"));
        }
    }
    for o in &opts.extra {
        option(o.clone());
    }
    s.push_str("set -eu\ntask=${SLURM_ARRAY_TASK_ID:?not a task of a Slurm array}\n");
    s.push_str(&format!(
        "exec {} --config-dir {} campaign {} --runs {} --seed {} --shard \"$task/{}\" --jobs \"${{SLURM_CPUS_PER_TASK:-1}}\" --out {}\"/shard-$task.jsonl\" --resume",
        q(&m.pico),
        q(&m.config_dir),
        q(&m.scenario),
        m.runs,
        m.seed,
        m.tasks,
        q(folder),
    ));
    for a in &m.run_args {
        s.push(' ');
        s.push_str(&quote(a));
    }
    s.push('\n');
    s
}

/// `word` quoted for a POSIX shell.
fn quote(word: &str) -> String {
    format!("'{}'", word.replace('\'', "'\\''"))
}

/// Writes a new file (never through a link, never over an existing one).
fn write_new(path: &Path, text: &str, mode: u32) -> Result<(), SlurmError> {
    use std::io::Write;
    use std::os::unix::fs::OpenOptionsExt;
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(mode)
        .custom_flags(libc::O_NOFOLLOW | libc::O_CLOEXEC)
        .open(path)
        .map_err(io(path))?;
    f.write_all(text.as_bytes()).map_err(io(path))
}

/// Writes the manifest (a new file renamed over the old one).
fn save(folder: &Path, m: &Manifest) -> Result<(), SlurmError> {
    let path = folder.join(MANIFEST);
    let tmp = folder.join(format!(".{MANIFEST}.{}", std::process::id()));
    let _ = std::fs::remove_file(&tmp);
    let json = serde_json::to_string_pretty(m).unwrap_or_default() + "\n";
    write_new(&tmp, &json, 0o600)?;
    std::fs::rename(&tmp, &path).map_err(io(&path))
}

/// Reads the manifest of `folder`.
pub fn load(folder: &Path) -> Result<Manifest, SlurmError> {
    let path = folder.join(MANIFEST);
    let bad = |why: String| SlurmError::Folder {
        path: folder.to_owned(),
        why,
    };
    let text = pico_world::read_text(&path, pico_world::MAX_INPUT_BYTES)
        .map_err(|e| bad(format!("not a Slurm campaign's folder ({MANIFEST}: {e})")))?;
    serde_json::from_str(&text).map_err(|e| bad(format!("{MANIFEST}: {e}")))
}

/// Submits the array's `tasks` and returns the job id.
fn sbatch(folder: &Path, tasks: &[u64]) -> Result<String, SlurmError> {
    let list: Vec<String> = tasks.iter().map(u64::to_string).collect();
    let array = format!("--array={}", list.join(","));
    let out = Command::new("sbatch")
        .args(["--parsable", &array])
        .arg(folder.join(SCRIPT))
        .current_dir(folder)
        .output()
        .map_err(|e| SlurmError::Slurm {
            command: "sbatch".into(),
            why: e.to_string(),
        })?;
    let said = |o: &[u8]| String::from_utf8_lossy(o).trim().to_owned();
    if !out.status.success() {
        return Err(SlurmError::Slurm {
            command: format!("sbatch {array} {SCRIPT}"),
            why: said(&out.stderr),
        });
    }
    // `--parsable` prints `JOBID` or `JOBID;CLUSTER`.
    let stdout = said(&out.stdout);
    let job = stdout.split(';').next().unwrap_or_default().to_owned();
    if job.is_empty() || !job.bytes().all(|b| b.is_ascii_digit()) {
        return Err(SlurmError::Slurm {
            command: "sbatch --parsable".into(),
            why: format!("expected a job id, got '{stdout}'"),
        });
    }
    Ok(job)
}

/// Resubmits the tasks whose shards miss seeds (each runs only its missing
/// seeds: a task's campaign resumes its shard file). Refused while a task is
/// still queued or running; `None` when every seed has its line.
pub fn resume(folder: &Path) -> Result<Option<Submission>, SlurmError> {
    installed("sbatch")?;
    let mut m = load(folder)?;
    for (task, s) in states(&m)? {
        if s.active() {
            return Err(SlurmError::Busy {
                task,
                job: s.job,
                state: s.state,
            });
        }
    }
    let missing: Vec<u64> = (1..=m.tasks)
        .filter(|&t| !missing_seeds(folder, &m, t).is_empty())
        .collect();
    if missing.is_empty() {
        return Ok(None);
    }
    let job = sbatch(folder, &missing)?;
    let sub = Submission {
        job,
        tasks: missing,
    };
    m.submissions.push(sub.clone());
    save(folder, &m)?;
    Ok(Some(sub))
}

/// The seeds of task `task` that its shard file has no line for.
pub fn missing_seeds(folder: &Path, m: &Manifest, task: u64) -> Vec<u64> {
    let have: std::collections::BTreeSet<u64> = super::read_results(&shard_file(folder, task))
        .unwrap_or_default()
        .iter()
        .map(|l| l.seed)
        .collect();
    seeds(m.seed, m.runs, Some((task, m.tasks)))
        .into_iter()
        .filter(|s| !have.contains(s))
        .collect()
}

#[cfg(test)]
mod tests;
