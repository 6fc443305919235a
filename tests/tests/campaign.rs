//! `pico campaign` end to end (issue 10): real `pico run`s in parallel
//! instances, one JSON line per run, resume and shards.
#![allow(clippy::unwrap_used, clippy::expect_used)] // failed expectations are failed tests

use pico_tests::{pico, workspace};
use std::path::{Path, PathBuf};

fn scenario() -> String {
    workspace()
        .join("config/scenarios/escape-random.toml")
        .display()
        .to_string()
}

fn out(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pico-campaign-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(format!("{tag}.jsonl"))
}

fn lines(path: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn campaign(path: &Path, extra: &[&str]) -> String {
    let sc = scenario();
    let mut args = vec![
        "campaign",
        &sc,
        "--jobs",
        "2",
        "--out",
        path.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let (code, stdout, stderr) = pico(&args);
    assert_eq!(code, Some(0), "{stdout}{stderr}");
    stdout
}

fn by_seed(v: &[serde_json::Value]) -> Vec<(u64, String, f64)> {
    let mut out: Vec<(u64, String, f64)> = v
        .iter()
        .map(|l| {
            (
                l["seed"].as_u64().unwrap(),
                l["outcome"].as_str().unwrap().to_owned(),
                l["sim_time_s"].as_f64().unwrap(),
            )
        })
        .collect();
    out.sort_by_key(|l| l.0);
    out
}

#[test]
fn a_campaign_of_4_runs_writes_4_lines_and_a_summary() {
    let path = out("four");
    let stdout = campaign(&path, &["--runs", "4"]);
    let l = lines(&path);
    assert_eq!(l.len(), 4);
    assert_eq!(
        by_seed(&l).iter().map(|r| r.0).collect::<Vec<_>>(),
        vec![1, 2, 3, 4]
    );
    assert!(l.iter().all(|r| r["outcome"] == "success"), "{l:?}");
    assert!(
        stdout.contains("campaign escape-random: 4 runs"),
        "{stdout}"
    );
    assert!(stdout.contains("4/4 = 100.0 %"), "{stdout}");
    assert!(stdout.contains("95 % Wilson interval"), "{stdout}");
}

#[test]
fn a_run_that_bumped_is_not_counted_as_a_success() {
    // Seed 1 finished earlier with the mission's outcome "success" but a
    // bump; the campaign resumes with seed 2 and judges both.
    let path = out("bumped");
    let bumped = serde_json::json!({
        "seed": 1, "outcome": "success", "reason": "PICO escaped", "bumps": 1,
        "max_standstill_s": 1.0, "sim_time_s": 20.0, "wall_time_s": 0.5,
        "localisation_rms_m": null, "localisation_max_m": null,
        "restarts": 0, "swaps": 0, "chaos": 0, "picture": null
    });
    std::fs::write(&path, format!("{bumped}\n")).unwrap();
    let stdout = campaign(&path, &["--runs", "2", "--resume"]);
    let l = lines(&path);
    assert_eq!(
        by_seed(&l).iter().map(|r| r.0).collect::<Vec<_>>(),
        vec![1, 2]
    );
    let fresh = l.iter().find(|r| r["seed"] == 2).unwrap();
    assert_eq!(fresh["outcome"], "success", "{fresh}");
    assert_eq!(fresh["bumps"], 0, "{fresh}");
    assert!(
        stdout.contains("| success (done, no bump, never still > 30 s) | 1/2 = 50.0 %"),
        "{stdout}"
    );
    assert!(
        stdout.contains("seed 1: success"),
        "the bumped run is listed: {stdout}"
    );
}

#[test]
fn an_interrupted_campaign_resumes_without_repeating_finished_runs() {
    let path = out("resume");
    campaign(&path, &["--runs", "2"]);
    let before = std::fs::read_to_string(&path).unwrap();
    // As if the campaign of 4 had been interrupted after 2 runs.
    let stdout = campaign(&path, &["--runs", "4", "--resume"]);
    let after = std::fs::read_to_string(&path).unwrap();
    assert!(
        after.starts_with(&before),
        "finished lines are kept as they were"
    );
    let l = lines(&path);
    assert_eq!(
        by_seed(&l).iter().map(|r| r.0).collect::<Vec<_>>(),
        vec![1, 2, 3, 4],
        "each seed once"
    );
    assert!(stdout.contains("4 runs"), "{stdout}");
}

#[test]
fn shards_1_of_2_and_2_of_2_together_equal_the_whole() {
    let whole = out("whole");
    campaign(&whole, &["--runs", "4"]);
    let (a, b) = (out("shard1"), out("shard2"));
    campaign(&a, &["--runs", "4", "--shard", "1/2"]);
    campaign(&b, &["--runs", "4", "--shard", "2/2"]);
    let mut joined = lines(&a);
    joined.extend(lines(&b));
    // Lockstep runs are deterministic: the same seeds give the same runs.
    assert_eq!(by_seed(&joined), by_seed(&lines(&whole)));
    assert_eq!(lines(&a).len(), 2);
}

#[test]
fn bad_campaign_arguments_are_refused() {
    let sc = scenario();
    let (code, _, err) = pico(&["campaign", &sc, "--shard", "3/2"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("1 <= I <= K"), "{err}");
    let (code, _, err) = pico(&["campaign", "/nonexistent.toml", "--runs", "1"]);
    assert_eq!(code, Some(2), "{err}");
}

#[test]
fn resume_mends_a_cut_off_last_line_and_counts_a_seed_run_twice_once() {
    let path = out("mended");
    campaign(&path, &["--runs", "2"]);
    let whole = std::fs::read_to_string(&path).unwrap();
    let first = whole.lines().next().unwrap();
    // Seed 1 twice, then a line cut off mid-write (as by a killed campaign).
    let cut = format!("{first}\n{whole}{}", &first[..first.len() / 2]);
    std::fs::write(&path, cut).unwrap();
    let stdout = campaign(&path, &["--runs", "3", "--resume"]);
    assert!(
        stdout.contains("campaign escape-random: 3 runs"),
        "{stdout}"
    );
    assert!(stdout.contains("| 3/3 = 100.0 %"), "{stdout}");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(
        text.ends_with('\n') && text.lines().all(|l| l.ends_with('}')),
        "the cut-off line is gone: {text}"
    );
    let seeds: Vec<u64> = lines(&path)
        .iter()
        .map(|l| l["seed"].as_u64().unwrap())
        .collect();
    assert_eq!(seeds.iter().filter(|&&s| s == 3).count(), 1, "{seeds:?}");
}

#[test]
fn two_campaigns_on_one_results_file_do_not_interleave() {
    let path = out("locked");
    let sc = scenario();
    let p = path.to_str().unwrap().to_owned();
    let mut first = std::process::Command::new(pico_tests::bin("pico"))
        .arg("--config-dir")
        .arg(workspace().join("config"))
        .args(["campaign", &sc, "--runs", "6", "--jobs", "1", "--out", &p])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // The first holds the file once it has run its checks and opened it.
    while !path.exists() {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let (code, stdout, stderr) = pico(&["campaign", &sc, "--runs", "2", "--out", &p]);
    assert!(first.wait().unwrap().success());
    assert_eq!(code, Some(2), "{stdout}{stderr}");
    assert!(
        stderr.contains("another campaign is writing it"),
        "{stderr}"
    );
    let seeds: Vec<u64> = by_seed(&lines(&path)).iter().map(|r| r.0).collect();
    assert_eq!(seeds, vec![1, 2, 3, 4, 5, 6]);
}

#[test]
fn pico_compare_tells_reports_apart_by_key_less_the_wall_clock() {
    let run = pico_tests::run_scenario("escape-2019.toml", &["--seed", "1"]);
    let dir = tempfile::tempdir().unwrap();
    let report = serde_json::to_value(&run.report).unwrap();
    let write = |name: &str, v: &serde_json::Value| {
        let p = dir.path().join(name);
        std::fs::write(&p, v.to_string()).unwrap();
        p
    };
    let a = write("a.json", &report);
    // Another wall time and latency: the same run.
    let mut later = report.clone();
    later["wall_time_s"] = serde_json::json!(99.0);
    later["late_ticks"] = serde_json::json!(3);
    let b = write("b.json", &later);
    let (code, out, err) = pico(&["compare", a.to_str().unwrap(), b.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{out}{err}");
    assert!(out.contains("1 of 1 the same"), "{out}");
    // A bump more: told, by key.
    let mut bumped = report.clone();
    bumped["bumps"] = serde_json::json!(1);
    let c = write("c.json", &bumped);
    let (code, out, _) = pico(&["compare", a.to_str().unwrap(), c.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains(": bumps"), "{out}");
    // Two folders: the report beside the one of the same name, the point
    // map a hospital run builds beside its report left out.
    for side in ["old", "new"] {
        std::fs::create_dir_all(dir.path().join(side)).unwrap();
        std::fs::copy(&a, dir.path().join(side).join("run.json")).unwrap();
        std::fs::write(dir.path().join(side).join("run.pointmap.json"), "{}").unwrap();
    }
    let (old, new) = (dir.path().join("old"), dir.path().join("new"));
    let (code, out, err) = pico(&["compare", old.to_str().unwrap(), new.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{out}{err}");
    assert!(out.contains("1 of 1 the same"), "{out}");
    // Not a report: bad input.
    let d = write("d.json", &serde_json::json!({"outcome": "success"}));
    let (code, _, err) = pico(&["compare", a.to_str().unwrap(), d.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("not a run report"), "{err}");
}
