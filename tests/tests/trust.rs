//! What a hostile but fair user or a fault must not break (issue 19): a
//! restarted base, two sets on one instance, bad and impossible inputs,
//! another local user, a full disk. Real processes throughout.
#![allow(clippy::unwrap_used, clippy::expect_used)] // failed expectations are failed tests
#![allow(clippy::print_stderr)] // a skipped test and a measured figure say so
#![allow(clippy::disallowed_methods)] // tests bound waits by wall time

use pico_tests::{fresh_instance, scenario_path, status, stop, up};
use pico_world::report::Outcome;
use std::time::{Duration, Instant};

#[test]
fn a_killed_base_restarts_the_whole_set_which_drives_again_at_once() {
    let instance = fresh_instance("base-rt");
    let set = up("hospital", &instance);
    // Let it drive for a while, so that every worker is well past tick 0.
    let t0 = Instant::now();
    while status(&instance).last_tick("drive").unwrap_or(0) < 90 {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "drive never got past tick 90"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let before = status(&instance);
    let sim = before.pid("sim").unwrap();
    let drive = before.pid("drive").unwrap();
    let killed = Instant::now();
    unsafe { libc::kill(sim as i32, libc::SIGKILL) };
    // Driving again: a new drive handles the new base's ticks, and goes on.
    let mut first: Option<(u64, Duration)> = None;
    let again = loop {
        let s = status(&instance);
        if let (Some(pid), Some(tick)) = (s.pid("drive"), s.last_tick("drive"))
            && pid != drive
        {
            match first {
                None => first = Some((tick, killed.elapsed())),
                Some((t, at)) if tick > t => break (s, at),
                _ => {}
            }
        }
        assert!(
            killed.elapsed() < Duration::from_secs(30),
            "the set did not drive again within 30 s of the base's restart:\n{s}"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    let (s, at) = again;
    eprintln!("SIGKILL of the base → a new drive handling new ticks after {at:?}\n{s}");
    // The set restarts in order (0.25 s measured on a quiet machine; 2.4 s
    // was seen with two campaigns beside the suite). The bound is for a
    // robot left standing, not a speed figure (BENCHMARKS.md has that).
    assert!(
        at < Duration::from_secs(8),
        "the set drove again only {at:?} after the base was killed"
    );
    assert!(s.all_running(), "{s}");
    stop(&instance, set);
}

#[test]
fn a_base_killed_by_chaos_in_lockstep_restarts_the_set_and_the_run_succeeds() {
    let out = pico_tests::run_scenario(
        "hospital-2019-open.toml",
        &["--cabinets", "0", "--chaos", "kill-base:at=10s"],
    );
    let r = &out.report;
    assert_eq!(r.outcome, Outcome::Success, "{}", out.stdout);
    assert_eq!(r.bumps, 0);
    assert!(r.max_standstill_s < 30.0);
    assert_eq!(r.restarts["sim"], 1, "{r:?}");
    let alerts = format!("{:?}", r.alerts);
    assert!(alerts.contains("restarting the whole set"), "{alerts}");
    assert!(
        r.chaos.iter().any(|c| c.kind == "kill-base"
            && c.worker == "sim"
            && c.text.contains("killed the base")),
        "{:?}",
        r.chaos
    );
}

#[test]
fn kills_chaos_injects_do_not_count_towards_the_restart_intensity() {
    // The hospital set with a restart intensity of 2 in an hour, and a kill
    // every second of sim time: every worker is killed more often than
    // that. Those are the supervisor's own faults, not a crash loop: the run
    // goes on and succeeds.
    let dir = tempfile::tempdir().unwrap();
    let set = dir.path().join("hospital-strict.toml");
    let mut text =
        std::fs::read_to_string(pico_tests::workspace().join("config/sets/hospital.toml")).unwrap();
    text.push_str("\n[supervision]\nintensity = 2\nintensity-period-s = 3600\n");
    std::fs::write(&set, text).unwrap();
    let out = pico_tests::run_scenario(
        "hospital-2019-open.toml",
        &[
            "--cabinets",
            "0",
            "--chaos",
            "kill:every=1s",
            "--set",
            set.to_str().unwrap(),
        ],
    );
    let r = &out.report;
    assert_eq!(r.outcome, Outcome::Success, "{}", out.stdout);
    assert_eq!(r.bumps, 0);
    let most = r.restarts.values().copied().max().unwrap_or(0);
    assert!(most > 2, "{:?}", r.restarts);
}

#[test]
fn two_runs_on_one_instance_at_the_same_moment_never_both_run() {
    let instance = fresh_instance("twice");
    let dir = tempfile::tempdir().unwrap();
    let scenario = scenario_path("hospital-2019-open.toml");
    let start = |k: usize| {
        let report = dir.path().join(format!("r{k}.json")).display().to_string();
        std::process::Command::new(pico_tests::bin("pico"))
            .arg("--config-dir")
            .arg(pico_tests::workspace().join("config"))
            .args(["run", &scenario, "--cabinets", "0", "--instance", &instance])
            .args(["--report", &report])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (start(0), start(1));
    let outs = [a.wait_with_output().unwrap(), b.wait_with_output().unwrap()];
    let text = |o: &std::process::Output| {
        format!(
            "{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        )
    };
    let ran: Vec<usize> = (0..2)
        .filter(|&k| outs[k].status.code() == Some(0))
        .collect();
    assert_eq!(
        ran.len(),
        1,
        "exactly one runs:\n{}\n---\n{}",
        text(&outs[0]),
        text(&outs[1])
    );
    let refused = 1 - ran[0];
    assert!(
        text(&outs[refused]).contains("in use by another set")
            || text(&outs[refused]).contains("already has a running supervisor"),
        "{}",
        text(&outs[refused])
    );
    let report: pico_world::report::Report = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join(format!("r{}.json", ran[0]))).unwrap(),
    )
    .unwrap();
    assert_eq!(report.outcome, Outcome::Success);
    assert!(report.sim_time_s < 60.0, "{report:?}");
    assert_eq!(report.bumps, 0);
}

/// A set file in `dir` with one worker, a shell script that passes the
/// `--check` pre-flight and then does `then`.
fn script_set(dir: &std::path::Path, name: &str, then: &str) -> String {
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(
        &path,
        format!(
            "name = \"{name}\"\n[[worker]]\nname = \"w\"\nbinary = \"/bin/sh\"\nargs = [\"-c\", \"test \\\"$PICO_CHECK\\\" = true && exit 0; {then}\"]\n"
        ),
    )
    .unwrap();
    path.display().to_string()
}

#[test]
fn a_worker_that_refuses_its_input_at_run_time_is_never_restarted() {
    let dir = tempfile::tempdir().unwrap();
    let set = script_set(dir.path(), "refuses", "exit 2");
    let instance = fresh_instance("refuse");
    let (code, out, err) = pico_tests::pico(&["up", &set, "--instance", &instance]);
    assert_eq!(code, Some(1), "{out}{err}");
    assert!(
        out.contains("StartFailed") && out.contains("status 2"),
        "{out}{err}"
    );
    assert!(!err.contains("; restarting"), "restarted: {err}");
}

#[test]
fn a_worker_that_crashes_while_the_set_starts_waits_out_its_backoff() {
    let dir = tempfile::tempdir().unwrap();
    let set = script_set(dir.path(), "crashes", "exit 1");
    let instance = fresh_instance("backoff");
    let t0 = Instant::now();
    let (code, out, err) = pico_tests::pico(&["up", &set, "--instance", &instance]);
    let took = t0.elapsed();
    assert_eq!(code, Some(1), "{out}{err}");
    assert!(out.contains("restarting does not help"), "{out}{err}");
    // Five restarts allowed, 20 + 40 + 80 + 160 + 320 ms apart: the backoff
    // is waited, not only logged (a lower bound, which load cannot break).
    assert!(took >= Duration::from_millis(620), "stopped after {took:?}");
}

#[test]
fn a_worker_stopped_by_sigterm_on_its_own_leaves_nothing_behind() {
    let instance = fresh_instance("alone");
    let mut probe = pico_tests::Proc::start("pico-probe", &instance, &["listen"]);
    let inst = pico_harness::Instance::new(&instance).unwrap();
    let t0 = Instant::now();
    while inst.shm_entries().is_empty() {
        assert!(
            t0.elapsed() < Duration::from_secs(10),
            "the probe never joined"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    probe.signal(libc::SIGTERM);
    let status = probe
        .wait(Duration::from_secs(10))
        .expect("the probe stops");
    assert!(status.success(), "{status:?}");
    assert!(inst.shm_entries().is_empty(), "{:?}", inst.shm_entries());
    assert!(!inst.root_dir().exists(), "{}", inst.root_dir().display());
}

/// A 64 KiB tmpfs, filled, for the full-disk tests; `None` (with a message)
/// where this test cannot mount one (not root).
struct FullDisk {
    dir: tempfile::TempDir,
}

impl FullDisk {
    fn new() -> Option<Self> {
        let dir = tempfile::tempdir().unwrap();
        let mounted = std::process::Command::new("mount")
            .args(["-t", "tmpfs", "-o", "size=64k", "tmpfs"])
            .arg(dir.path())
            .status()
            .is_ok_and(|s| s.success());
        if !mounted {
            pico_tests::cannot_run_here("cannot mount a tmpfs here (needs root)");
            return None;
        }
        // Fill it to the last byte.
        let _ = std::fs::write(dir.path().join("fill"), vec![0u8; 1 << 20]);
        Some(Self { dir })
    }
}

impl Drop for FullDisk {
    fn drop(&mut self) {
        let _ = std::process::Command::new("umount")
            .arg(self.dir.path())
            .status();
    }
}

/// `pico run` of the open hospital, cabinet 0, in a fresh instance.
fn run_open(tag: &str, report: &std::path::Path, extra: &[&str]) -> (Option<i32>, String, String) {
    let instance = fresh_instance(tag);
    let scenario = scenario_path("hospital-2019-open.toml");
    let mut args = vec!["run", &scenario, "--cabinets", "0", "--instance", &instance];
    args.extend(["--report", report.to_str().unwrap()]);
    args.extend_from_slice(extra);
    pico_tests::pico(&args)
}

#[test]
fn a_report_on_a_full_disk_fails_once_naming_the_path() {
    let Some(disk) = FullDisk::new() else { return };
    let report = disk.dir.path().join("r.json");
    let (code, out, err) = run_open("full", &report, &[]);
    assert_eq!(code, Some(1), "{out}{err}");
    assert!(
        err.contains(report.to_str().unwrap()) || err.contains("r.sim.json"),
        "{err}"
    );
    assert!(err.contains("No space left on device"), "{err}");
    // Once: the simulator is not restarted to run the whole scenario again.
    assert!(!err.contains("; restarting"), "restarted: {out}{err}");
}

#[test]
fn a_recording_cut_by_a_full_disk_is_reported_incomplete() {
    let Some(disk) = FullDisk::new() else { return };
    let recording = disk.dir.path().join("run.picorec");
    let report = tempfile::tempdir().unwrap();
    let report = report.path().join("r.json");
    let (code, out, err) = run_open(
        "fullrec",
        &report,
        &["--record", recording.to_str().unwrap()],
    );
    assert_eq!(code, Some(1), "the exit status says so: {out}{err}");
    assert!(out.contains("recording: INCOMPLETE"), "{out}{err}");
    let r: pico_world::report::Report =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert!(
        r.recording.as_deref().unwrap().starts_with("incomplete"),
        "{r:?}"
    );
}

#[test]
fn an_export_onto_a_disk_that_fills_up_stops_at_once_and_leaves_no_partial_file() {
    let dir = tempfile::tempdir().unwrap();
    let recording = dir.path().join("run.picorec");
    let report = dir.path().join("r.json");
    let (code, out, err) = run_open(
        "fullexp",
        &report,
        &["--record", recording.to_str().unwrap()],
    );
    assert_eq!(code, Some(0), "{out}{err}");
    // A 128 KiB disk: the export's first few hundred samples fit, the rest not.
    let disk = tempfile::tempdir().unwrap();
    let mounted = std::process::Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=128k", "tmpfs"])
        .arg(disk.path())
        .status()
        .is_ok_and(|s| s.success());
    assert!(mounted, "mounting a tmpfs needs root, as CI runs");
    struct Unmount<'a>(&'a std::path::Path);
    impl Drop for Unmount<'_> {
        fn drop(&mut self) {
            let _ = std::process::Command::new("umount").arg(self.0).status();
        }
    }
    let _unmount = Unmount(disk.path());
    let mcap = disk.path().join("run.mcap");
    let (code, out, err) = pico_tests::pico(&[
        "tap",
        "export",
        recording.to_str().unwrap(),
        "--mcap",
        mcap.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(1), "{out}{err}");
    assert!(!mcap.exists(), "a partial file was left");
    assert!(
        err.contains(&format!("error: cannot write {}", mcap.display())),
        "{err}"
    );
    assert!(
        err.lines().count() < 300,
        "{} lines:\n{err}",
        err.lines().count()
    );
}

#[test]
fn a_campaign_whose_runs_fail_to_run_exits_non_zero() {
    // Every run's supervisor is killed by its own base: no run leaves a report.
    let dir = tempfile::tempdir().unwrap();
    let set = dir.path().join("dies.toml");
    std::fs::write(
        &set,
        "name = \"dies\"\n[[worker]]\nname = \"sim\"\nbinary = \"/bin/sh\"\nbase = true\nargs = [\"-c\", \"test \\\"$PICO_CHECK\\\" = true && exit 0; kill -9 $PPID\"]\n",
    )
    .unwrap();
    let out = dir.path().join("c.jsonl");
    let (code, stdout, err) = pico_tests::pico(&[
        "campaign",
        &scenario_path("hospital-2019-open.toml"),
        "--runs",
        "2",
        "--jobs",
        "1",
        "--set",
        set.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(1), "{stdout}{err}");
    assert!(err.contains("2 of 2 runs failed to run"), "{stdout}{err}");
}

#[test]
fn a_run_on_a_shorter_instance_name_leaves_the_longer_one_running() {
    // `q` must not clean up `q_x`: once a prefix match removed all of a
    // running set's shared memory.
    let short = fresh_instance("pfx");
    let long = format!("{}_x", short.name());
    let set = up("spin", &long);
    let inst = pico_harness::Instance::new(&long).unwrap();
    let before = inst.shm_entries();
    let report = tempfile::tempdir().unwrap();
    let report = report.path().join("r.json");
    let scenario = scenario_path("hospital-2019-open.toml");
    let (code, out, err) = pico_tests::pico(&[
        "run",
        &scenario,
        "--cabinets",
        "0",
        "--instance",
        &short,
        "--report",
        report.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{out}{err}");
    let after = inst.shm_entries();
    // Every service and the node-counting segment stay (connections of
    // short-lived clients such as `pico status` come and go by themselves).
    let lasting = |e: &&String| !e.ends_with(".connection");
    assert!(
        before.iter().filter(lasting).all(|e| after.contains(e)),
        "{before:?} → {after:?}"
    );
    assert!(
        status(&long).any_running(),
        "the longer instance's set still runs"
    );
    stop(&long, set);
    let _ = inst.remove_leftovers();
}
