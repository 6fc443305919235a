//! Campaigns on a real Slurm (issue 34): Debian's `slurmctld`, `slurmd` and
//! `munged`, a one-node cluster on loopback started by the test
//! (`scripts/slurm-cluster`; `scripts/system-deps --slurm` installs them).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // failed expectations are failed tests
#![allow(clippy::disallowed_methods)] // the waits are bounded by wall time

use pico_tests::{bin, bin_dir, workspace};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

/// A one-node cluster of the test's own, stopped when dropped.
struct Cluster {
    dir: PathBuf,
}

impl Cluster {
    fn start(dir: &Path, port: u16) -> Self {
        let out = Command::new(workspace().join("scripts/slurm-cluster"))
            .args(["start", dir.to_str().unwrap(), &port.to_string()])
            .output()
            .expect("scripts/slurm-cluster runs");
        assert!(
            out.status.success(),
            "the one-node Slurm cluster did not start (scripts/system-deps --slurm installs Slurm): {}",
            String::from_utf8_lossy(&out.stderr)
        );
        Self {
            dir: dir.to_owned(),
        }
    }

    fn conf(&self) -> PathBuf {
        self.dir.join("slurm.conf")
    }

    /// `pico …` as a user of this cluster runs it.
    fn pico(&self, args: &[&str]) -> (Option<i32>, String, String) {
        let out = Command::new(bin("pico"))
            .arg("--config-dir")
            .arg(workspace().join("config"))
            .args(args)
            .env("SLURM_CONF", self.conf())
            .output()
            .expect("pico runs");
        texts(&out)
    }

    fn slurm(&self, command: &str, args: &[&str]) -> String {
        let out = Command::new(command)
            .args(args)
            .env("SLURM_CONF", self.conf())
            .output()
            .expect("a Slurm command runs");
        assert!(
            out.status.success(),
            "{command} {args:?}: {:?}",
            texts(&out)
        );
        texts(&out).1
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let _ = Command::new(workspace().join("scripts/slurm-cluster"))
            .args(["stop", self.dir.to_str().unwrap_or_default()])
            .status();
    }
}

fn texts(out: &Output) -> (Option<i32>, String, String) {
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn scenario() -> String {
    workspace()
        .join("config/scenarios/hospital-2019-final.toml")
        .display()
        .to_string()
}

/// Each run's seed, outcome, sim time, bumps and end pose: what must be the
/// same wherever the run ran.
fn runs(path: &Path) -> Vec<(u64, String, String, u64, String)> {
    let mut out: Vec<_> = std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            (
                v["seed"].as_u64().unwrap(),
                v["outcome"].as_str().unwrap().to_owned(),
                v["sim_time_s"].to_string(),
                v["bumps"].as_u64().unwrap(),
                v["end"].to_string(),
            )
        })
        .collect();
    out.sort_by_key(|r| r.0);
    out
}

fn lines_in(path: &Path) -> usize {
    std::fs::read_to_string(path).map_or(0, |t| t.lines().count())
}

#[test]
fn a_slurm_campaign_with_a_task_cancelled_halfway_resumes_and_merges_into_the_local_campaign() {
    let tmp = tempfile::tempdir().unwrap();
    let cluster = Cluster::start(&tmp.path().join("cluster"), 16817);
    // The 2019 escape room: its runs take a second, so the 20 of them run
    // three times over (local, on the cluster, resumed) in well under a
    // minute.
    let sc = workspace()
        .join("config/scenarios/escape-2019.toml")
        .display()
        .to_string();
    let local = tmp.path().join("local.jsonl");
    let (code, stdout, stderr) = cluster.pico(&[
        "campaign",
        &sc,
        "--runs",
        "20",
        "--jobs",
        "2",
        "--out",
        local.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{stdout}{stderr}");

    let out = tmp.path().join("cluster.jsonl");
    let (code, stdout, stderr) = cluster.pico(&[
        "campaign",
        &sc,
        "--runs",
        "20",
        "--out",
        out.to_str().unwrap(),
        "--slurm",
        "--tasks",
        "4",
    ]);
    assert_eq!(code, Some(0), "{stdout}{stderr}");
    let job = stdout
        .split("job ")
        .nth(1)
        .and_then(|s| s.split(',').next())
        .unwrap()
        .to_owned();
    let folder = tmp.path().join("cluster.jsonl.slurm");
    let shard2 = folder.join("shard-2.jsonl");

    // Task 2 cancelled halfway: some of its five runs done, not all.
    let deadline = Instant::now() + Duration::from_secs(120);
    while lines_in(&shard2) < 2 {
        assert!(Instant::now() < deadline, "task 2 never got going");
        std::thread::sleep(Duration::from_millis(50));
    }
    cluster.slurm("scancel", &[&format!("{job}_2")]);
    let (code, status, stderr) =
        cluster.pico(&["campaign", "status", folder.to_str().unwrap(), "--wait"]);
    assert_eq!(code, Some(0), "{status}{stderr}");
    let done_before = lines_in(&shard2);
    assert!(done_before < 5, "task 2 finished before it was cancelled");
    assert!(
        status.contains(&format!(
            "task 2 (job {job}_2): CANCELLED, {done_before}/5 runs; Slurm's reason:"
        )) && status.contains("runs the other"),
        "{status}"
    );
    for t in [1, 3, 4] {
        assert!(
            status.contains(&format!("task {t} (job {job}_{t}): COMPLETED, 5/5 runs")),
            "{status}"
        );
    }
    let others: Vec<String> = [1, 3, 4]
        .iter()
        .map(|t| std::fs::read_to_string(folder.join(format!("shard-{t}.jsonl"))).unwrap())
        .collect();

    let (code, stdout, stderr) =
        cluster.pico(&["campaign", "resume", folder.to_str().unwrap(), "--wait"]);
    assert_eq!(code, Some(0), "{stdout}{stderr}");
    assert!(stdout.contains("resubmitted task(s) 2 as job"), "{stdout}");
    // Only task 2 ran again, and only its missing seeds.
    for (t, before) in [1, 3, 4].iter().zip(&others) {
        let now = std::fs::read_to_string(folder.join(format!("shard-{t}.jsonl"))).unwrap();
        assert_eq!(&now, before, "shard {t} changed");
    }
    let again = stdout
        .split("as job ")
        .nth(1)
        .and_then(|s| s.split(';').next())
        .unwrap();
    let log = std::fs::read_to_string(folder.join(format!("slurm-{again}_2.out"))).unwrap();
    assert!(
        log.contains(&format!("1/{} runs", 5 - done_before)),
        "the resumed task ran more than the missing seeds:\n{log}"
    );
    let mut seeds: Vec<u64> = runs(&shard2).iter().map(|r| r.0).collect();
    seeds.dedup();
    assert_eq!(seeds, vec![2, 6, 10, 14, 18]);

    // The merge is the local campaign, seed for seed.
    assert!(stdout.contains("| 20/20"), "{stdout}");
    assert_eq!(runs(&out), runs(&local));

    // Shards of two builds are not one campaign: the same binaries but one
    // changed by a byte run task 3 into a copy of the folder.
    let other_bin = tmp.path().join("other-bin");
    std::fs::create_dir_all(&other_bin).unwrap();
    for e in std::fs::read_dir(bin_dir()).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if (name == "pico" || name.starts_with("pico-")) && !name.contains('.') && p.is_file() {
            std::fs::copy(&p, other_bin.join(&name)).unwrap();
        }
    }
    let drive = other_bin.join("pico-drive");
    let mut bytes = std::fs::read(&drive).unwrap();
    bytes.push(0);
    std::fs::write(&drive, bytes).unwrap();
    let mixed = tmp.path().join("mixed.slurm");
    std::fs::create_dir_all(&mixed).unwrap();
    for f in [
        "campaign.json",
        "shard-1.jsonl",
        "shard-2.jsonl",
        "shard-4.jsonl",
    ] {
        std::fs::copy(folder.join(f), mixed.join(f)).unwrap();
    }
    let built = Command::new(other_bin.join("pico"))
        .arg("--config-dir")
        .arg(workspace().join("config"))
        .args([
            "campaign", &sc, "--runs", "8", "--shard", "3/4", "--jobs", "2",
        ])
        .arg("--out")
        .arg(mixed.join("shard-3.jsonl"))
        .output()
        .unwrap();
    assert!(built.status.success(), "{:?}", texts(&built));
    let (code, stdout, stderr) = cluster.pico(&["campaign", "merge", mixed.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{stdout}{stderr}");
    let build = |f: &str| {
        let l = std::fs::read_to_string(mixed.join(f)).unwrap();
        let v: serde_json::Value = serde_json::from_str(l.lines().next().unwrap()).unwrap();
        v["build"].as_str().unwrap().to_owned()
    };
    let (ours, theirs) = (build("shard-1.jsonl"), build("shard-3.jsonl"));
    assert_ne!(ours, theirs);
    assert!(
        stderr.contains(&format!("build `{ours}`"))
            && stderr.contains(&format!("build `{theirs}`")),
        "{stderr}"
    );
}

#[test]
fn without_slurm_installed_slurm_says_so_in_one_line_and_nothing_changes() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("c.jsonl");
    let run = Command::new(bin("pico"))
        .arg("--config-dir")
        .arg(workspace().join("config"))
        .args(["campaign", &scenario(), "--runs", "4", "--slurm", "--out"])
        .arg(&out)
        .env("PATH", tmp.path())
        .output()
        .unwrap();
    let (code, stdout, stderr) = texts(&run);
    assert_eq!(code, Some(2), "{stdout}{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.starts_with("error: Slurm is not installed here"),
        "{stderr}"
    );
    assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), 0);
}

#[test]
fn a_staged_campaign_runs_the_copies_and_gives_the_same_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let cluster = Cluster::start(&tmp.path().join("cluster"), 16837);
    let stage = tmp.path().join("shared");
    let out = tmp.path().join("staged.jsonl");
    let sc = scenario();
    let (code, stdout, stderr) = cluster.pico(&[
        "campaign",
        &sc,
        "--runs",
        "2",
        "--out",
        out.to_str().unwrap(),
        "--slurm",
        "--stage",
        stage.to_str().unwrap(),
        "--slurm-opt=--job-name=staged",
        "--wait",
    ]);
    assert_eq!(code, Some(0), "{stdout}{stderr}");
    let script = std::fs::read_to_string(tmp.path().join("staged.jsonl.slurm/job.sh")).unwrap();
    let staged = |p: &str| format!("'{}'", stage.join(p).display());
    for want in [
        staged("bin/pico"),
        staged("config"),
        staged("inputs/hospital-2019-final.toml"),
        "#SBATCH --job-name=staged".to_owned(),
    ] {
        assert!(script.contains(&want), "{want} not in\n{script}");
    }
    assert!(stage.join("inputs/hospital-2019.json").is_file());
    assert!(stage.join("inputs/hospital-2019.points.json").is_file());
    let local = tmp.path().join("local.jsonl");
    let (code, stdout, stderr) = cluster.pico(&[
        "campaign",
        &sc,
        "--runs",
        "2",
        "--out",
        local.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{stdout}{stderr}");
    assert_eq!(runs(&out), runs(&local));
}
