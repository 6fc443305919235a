//! `pico campaign`: a local campaign, one submitted to Slurm, and following
//! one on Slurm (`status`, `resume`, `merge`).

use crate::cli::{CampaignArgs, CampaignCmd};
use crate::commands::{bin_dir, error, fail};
use pico_supervisor::campaign::merge::{self, MergeError};
use pico_supervisor::campaign::slurm::{self, SlurmError, SlurmOptions, Status};
use pico_supervisor::campaign::{self, CampaignError, RunLine};
use pico_supervisor::run;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Runs `pico campaign …`.
pub fn campaign(args: CampaignArgs, config: PathBuf) -> ExitCode {
    if let Some(on) = args.on {
        return follow(on);
    }
    let Some(scenario) = args.scenario else {
        error(&"a scenario is needed: `pico campaign SCENARIO`");
        return ExitCode::from(2);
    };
    // Without Slurm, `--slurm` says so before anything is read or written.
    if args.slurm
        && let Err(e) = slurm::installed("sbatch").and_then(|()| slurm::installed("squeue"))
    {
        return slurm_failed(&e);
    }
    let name = scenario
        .file_stem()
        .map_or("campaign".into(), |s| s.to_string_lossy().into_owned());
    let mut run_args = Vec::new();
    for (flag, v) in [
        ("--chaos", args.chaos.clone()),
        ("--localiser", args.localiser.clone()),
        ("--set", args.set.clone()),
        (
            "--pointmap",
            args.pointmap
                .as_ref()
                .map(|p| std::path::absolute(p).unwrap_or(p.clone()))
                .map(|p| p.display().to_string()),
        ),
    ] {
        if let Some(v) = v {
            run_args.extend([flag.to_owned(), v]);
        }
    }
    let req = campaign::CampaignRequest {
        out: args
            .out
            .unwrap_or_else(|| PathBuf::from("out/campaign").join(format!("{name}.jsonl"))),
        scenario: std::path::absolute(&scenario).unwrap_or(scenario),
        runs: args.runs,
        jobs: args
            .jobs
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(2, |n| n.get())),
        seed: args.seed,
        resume: args.resume,
        shard: args.shard,
        run_args,
        pico: bin_dir().join("pico"),
        config_dir: std::path::absolute(&config).unwrap_or(config),
    };
    // Every input, checked once before any run starts.
    let first = run::RunRequest {
        scenario: req.scenario.clone(),
        set: args.set,
        seed: Some(args.seed),
        localiser: args.localiser,
        chaos: args.chaos,
        config_dir: req.config_dir.clone(),
        bin_dir: bin_dir(),
        ..run::RunRequest::default()
    };
    if let Err(e) = run::check(&first) {
        return fail(&e);
    }
    if args.slurm {
        let opts = SlurmOptions {
            tasks: args.tasks,
            partition: args.partition,
            time: args.time,
            cpus_per_task: args.cpus_per_task,
            account: args.account,
            extra: args.slurm_opt,
            stage: args.stage,
        };
        return submit(&req, &opts, args.wait);
    }
    match campaign::run(&req) {
        Ok(lines) => finished(&name, &lines, &req.out),
        Err(e) => campaign_failed(&e),
    }
}

/// Submits `req` to Slurm; with `wait`, follows it to the merge.
fn submit(req: &campaign::CampaignRequest, opts: &SlurmOptions, wait: bool) -> ExitCode {
    let folder = slurm::folder_for(&req.out);
    let m = match slurm::submit(req, opts) {
        Ok(m) => m,
        Err(e) => return slurm_failed(&e),
    };
    let job = m.submissions.last().map_or("", |s| s.job.as_str());
    pico_supervisor::say!(
        "submitted {}: job {job}, {} tasks for {} runs; watch it with `pico campaign status {}`",
        m.name,
        m.tasks,
        m.runs,
        folder.display()
    );
    if wait {
        return wait_and_merge(&folder, None);
    }
    ExitCode::SUCCESS
}

/// `status`, `resume`, `merge`.
fn follow(on: CampaignCmd) -> ExitCode {
    match on {
        CampaignCmd::Status { folder, wait } => {
            if wait && let Err(e) = watch(&folder) {
                return slurm_failed(&e);
            }
            match Status::of(&folder) {
                Ok(st) => {
                    pico_supervisor::say_raw!("{}", st.render(&folder));
                    ExitCode::SUCCESS
                }
                Err(e) => slurm_failed(&e),
            }
        }
        CampaignCmd::Resume { folder, wait } => match slurm::resume(&folder) {
            Ok(None) => {
                pico_supervisor::say!("every seed has its run: nothing to resume");
                if wait {
                    wait_and_merge(&folder, None)
                } else {
                    ExitCode::SUCCESS
                }
            }
            Ok(Some(sub)) => {
                let tasks: Vec<String> = sub.tasks.iter().map(u64::to_string).collect();
                pico_supervisor::say!(
                    "resubmitted task(s) {} as job {}; each runs only its missing seeds",
                    tasks.join(", "),
                    sub.job
                );
                if wait {
                    wait_and_merge(&folder, None)
                } else {
                    ExitCode::SUCCESS
                }
            }
            Err(e) => slurm_failed(&e),
        },
        CampaignCmd::Merge { folder, out } => merge_into(&folder, out),
    }
}

/// Polls the folder until no task is queued or running, telling progress on
/// stderr as it changes.
fn watch(folder: &Path) -> Result<Status, SlurmError> {
    let mut said = String::new();
    loop {
        let st = Status::of(folder)?;
        let ok = st.lines.iter().filter(|l| l.met_the_mission()).count();
        let (running, pending) = st.tasks.values().fold((0, 0), |(r, p), (s, _, _)| {
            (
                r + usize::from(s.state == "RUNNING"),
                p + usize::from(s.state == "PENDING"),
            )
        });
        let line = format!(
            "{}/{} runs, {ok} succeeded; tasks: {running} running, {pending} waiting",
            st.lines.len(),
            st.manifest.runs
        );
        if line != said {
            #[allow(clippy::print_stderr)] // progress, as a local campaign's
            {
                eprintln!("{line}");
            }
            said = line;
        }
        if !st.active() {
            return Ok(st);
        }
        std::thread::sleep(std::time::Duration::from_secs(1));
    }
}

/// Waits for the campaign, then merges it.
fn wait_and_merge(folder: &Path, out: Option<PathBuf>) -> ExitCode {
    let st = match watch(folder) {
        Ok(st) => st,
        Err(e) => return slurm_failed(&e),
    };
    for t in st.failed() {
        if let Some((s, done, want)) = st.tasks.get(&t) {
            error(&format!(
                "task {t} (job {}_{t}) ended {} (Slurm's reason: {}) with {done} of {want} runs; `pico campaign resume {}` runs the rest",
                s.job,
                s.state,
                s.reason,
                folder.display()
            ));
        }
    }
    merge_into(folder, out)
}

/// Merges the folder's shards into `out` (default: the campaign's own) and
/// prints the summary.
fn merge_into(folder: &Path, out: Option<PathBuf>) -> ExitCode {
    let m = match slurm::load(folder) {
        Ok(m) => m,
        Err(e) => return slurm_failed(&e),
    };
    let merged = match merge::merge(folder, &m) {
        Ok(merged) => merged,
        Err(MergeError::Campaign(e)) => return campaign_failed(&e),
        Err(e) => {
            error(&e);
            return ExitCode::from(2);
        }
    };
    let out = out.unwrap_or(m.out.clone());
    if let Err(e) = merge::write(&out, &merged.lines) {
        return campaign_failed(&e);
    }
    if merged.duplicates > 0 {
        pico_supervisor::say!(
            "{} line(s) of seeds already merged were left out (a task ran them twice)",
            merged.duplicates
        );
    }
    let code = finished(&m.name, &merged.lines, &out);
    if !merged.missing.is_empty() {
        error(&format!(
            "{} of {} seeds have no run yet; `pico campaign resume {}` runs them",
            merged.missing.len(),
            m.runs,
            folder.display()
        ));
        return ExitCode::FAILURE;
    }
    code
}

/// Prints a finished campaign's summary; fails when runs could not run.
fn finished(name: &str, lines: &[RunLine], out: &Path) -> ExitCode {
    pico_supervisor::say_raw!("{}", campaign::summary(name, lines));
    pico_supervisor::say!("results: {}", out.display());
    let errors = lines
        .iter()
        .filter(|l| l.outcome == pico_supervisor::campaign::RunOutcome::Error)
        .count();
    if errors > 0 {
        error(&format!(
            "{errors} of {} runs failed to run (outcome `error`); see their logs beside {}",
            lines.len(),
            out.display()
        ));
        return ExitCode::FAILURE;
    }
    ExitCode::SUCCESS
}

fn campaign_failed(e: &CampaignError) -> ExitCode {
    error(e);
    ExitCode::from(match e {
        CampaignError::Busy { .. } | CampaignError::BadResults { .. } => 2,
        CampaignError::Io { .. } => 1,
    })
}

fn slurm_failed(e: &SlurmError) -> ExitCode {
    error(e);
    ExitCode::from(if e.is_bad_input() { 2 } else { 1 })
}
