//! End-to-end tests of the supervisor with real processes (issue 4).
#![allow(clippy::unwrap_used, clippy::expect_used)] // failed expectations are failed tests
#![allow(clippy::disallowed_methods)] // tests measure wall time to report and bound it

use pico_tests::{alive, fresh_instance, pico, replaced, status, stop, up};
use pico_world::report::Outcome;
use std::time::{Duration, Instant};

const WATCHDOG: Duration = Duration::from_secs(20);

#[test]
fn a_killed_worker_is_restarted_and_the_set_goes_on() {
    let instance = fresh_instance("sv-kill");
    let up = up("spin", &instance);
    let before = status(&instance);
    let old = before.pid("drive").unwrap();
    let sim = before.pid("sim").unwrap();
    unsafe { libc::kill(old as i32, libc::SIGKILL) };
    let (new, after) = replaced(&instance, "drive", old).expect("drive is restarted");
    eprintln!("SIGKILL → replacement running after {after:?}");
    assert!(alive(new));
    let s = status(&instance);
    assert_eq!(s.pid("sim"), Some(sim), "the rest of the set goes on");
    assert!(s.restarts("drive") == Some(1), "{s}");
    stop(&instance, up);
}

#[test]
fn a_stopped_worker_is_detected_as_hung_and_replaced() {
    let instance = fresh_instance("sv-hang");
    let up = up("spin", &instance);
    let old = status(&instance).pid("drive").unwrap();
    unsafe { libc::kill(old as i32, libc::SIGSTOP) };
    let (_, after) = replaced(&instance, "drive", old).expect("the hung worker is replaced");
    // How fast is a figure (BENCHMARKS.md), not a test: here only that it is.
    eprintln!("SIGSTOP → replacement running after {after:?}");
    assert!(!alive(old), "the hung process was killed");
    stop(&instance, up);
}

#[test]
fn a_crash_loop_hits_the_intensity_limit_and_stops_the_set() {
    let dir = pico_tests::scratch();
    let set = dir.join("crashy.toml");
    std::fs::write(
        &set,
        "name = \"crashy\"\n[supervision]\nintensity = 3\nintensity-period-s = 10\n[[worker]]\nname = \"crashy\"\nbinary = \"pico-probe\"\nargs = [\"talk\", \"--rate-hz\", \"100\", \"--crash-at\", \"5\"]\n",
    )
    .unwrap();
    let instance = fresh_instance("sv-loop");
    let t0 = Instant::now();
    let (code, _, err) = pico(&["up", set.to_str().unwrap(), "--instance", &instance]);
    eprintln!("crash loop stopped after {:?}", t0.elapsed());
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("restarted more than 3 times within 10 s"),
        "{err}"
    );
    assert!(
        err.contains("killed by signal 6"),
        "the crash is named: {err}"
    );
}

#[test]
fn killing_the_supervisor_leaves_no_orphan_after_3_s() {
    let instance = fresh_instance("sv-orphan");
    let up = up("spin", &instance);
    let s = status(&instance);
    let pids = [s.pid("sim").unwrap(), s.pid("drive").unwrap()];
    up.signal(libc::SIGKILL);
    std::thread::sleep(Duration::from_secs(3));
    for pid in pids {
        assert!(!alive(pid), "worker {pid} outlived its supervisor");
    }
}

#[test]
fn pico_stop_exits_cleanly_and_leaves_no_shared_memory() {
    let instance = fresh_instance("sv-stop");
    let up = up("spin", &instance);
    let s = status(&instance);
    let pids = [s.pid("sim").unwrap(), s.pid("drive").unwrap()];
    // A second `pico up` on the live instance is refused and changes nothing.
    let (code, _, err) = pico(&["up", "spin", "--instance", &instance]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("already has a running supervisor"), "{err}");
    stop(&instance, up);
    for pid in pids {
        assert!(!alive(pid));
    }
    let inst = pico_harness::Instance::new(&instance).unwrap();
    assert!(
        inst.shm_entries().is_empty(),
        "leftovers: {:?}",
        inst.shm_entries()
    );
    assert!(!inst.root_dir().exists());
}

#[test]
fn the_no_stall_rule_holds_when_the_commanding_worker_keeps_pico_still() {
    // A mission that keeps PICO still: the supervisor warns and escalates,
    // drive's recovery motion gets PICO moving, the same way in every run.
    let dir = tempfile::tempdir().unwrap();
    let scenario = pico_tests::still_scenario(dir.path(), 90);
    let run = |k: usize| {
        let report = dir.path().join(format!("still-{k}.json"));
        let instance = fresh_instance("sv-still");
        let (code, out, err) = pico(&[
            "run",
            scenario.to_str().unwrap(),
            "--set",
            "still",
            "--instance",
            &instance,
            "--report",
            report.to_str().unwrap(),
        ]);
        assert_eq!(code, Some(1), "a timeout is not a success: {out}{err}");
        pico_tests::report_less_wall_time(&report)
    };
    let r = run(0);
    assert_eq!(r.outcome, Outcome::Timeout, "{r:#?}");
    let max = r.max_standstill_s;
    assert!(max < 30.0, "longest standstill {max} s");
    let alerts = &r.alerts;
    assert!(alerts.iter().any(|a| a.contains("recover")), "{alerts:?}");
    assert!(
        alerts.iter().any(|a| a.contains("escalating")),
        "{alerts:?}"
    );
    // Lockstep: the recovery motions, and the alerts, at the same ticks.
    assert_eq!(r, run(1), "the same run twice");
}

#[test]
fn the_perception_chain_runs_as_processes_and_keeps_up_with_the_base() {
    let instance = fresh_instance("sv-chain");
    let up = up("perceive", &instance);
    let t0 = Instant::now();
    let row = |s: &pico_tests::Status, w: &str| Some((s.last_tick(w)?, s.published(w)?));
    loop {
        let s = status(&instance);
        if let (Some((sim_tick, _)), Some((det_tick, det_pub)), Some((per_tick, _))) =
            (row(&s, "sim"), row(&s, "detection"), row(&s, "perception"))
            && det_pub > 30
        {
            // Heartbeats are 100 ms apart, so a stage may trail by a few ticks.
            assert!(
                sim_tick.saturating_sub(det_tick) < 30 && sim_tick.saturating_sub(per_tick) < 30,
                "{s}"
            );
            break;
        }
        assert!(t0.elapsed() < WATCHDOG, "detection never published: {s}");
        std::thread::sleep(Duration::from_millis(100));
    }
    stop(&instance, up);
}

#[test]
fn the_base_starts_last_once_every_other_worker_is_up() {
    // The supervisor logs each start at debug level (its workers stay at
    // `warn`); the order of those lines is the order of the starts.
    let instance = fresh_instance("sv-order");
    let dir = pico_tests::scratch();
    let report = dir.join("report.json");
    let out = std::process::Command::new(pico_tests::bin("pico"))
        .arg("--config-dir")
        .arg(pico_tests::workspace().join("config"))
        .arg("run")
        .arg(pico_tests::scenario_path("escape-2019.toml"))
        .args([
            "--instance",
            &instance,
            "--report",
            report.to_str().unwrap(),
        ])
        .env("RUST_LOG", "debug")
        .env_remove("PICO_LOG")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    let started: Vec<&str> = err
        .lines()
        .filter(|l| l.contains(" started worker="))
        .filter_map(|l| l.split("worker=").nth(1)?.split_whitespace().next())
        .collect();
    let up = err.lines().position(|l| l.contains("the set is up"));
    let base = err.lines().position(|l| l.contains(" started worker=sim"));
    assert_eq!(started.last(), Some(&"sim"), "{err}");
    assert!(started.len() > 2, "the escape set's workers started: {err}");
    assert!(
        base < up && base.is_some(),
        "the set is up only with its base: {err}"
    );
}
