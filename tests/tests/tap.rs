//! The monitoring tap attaches to a running lockstep set and detaches again
//! without changing the run (issue 8, partly: list, echo, hz).
#![allow(clippy::unwrap_used, clippy::expect_used)] // failed expectations are failed tests
#![allow(clippy::disallowed_methods)] // the watchdog is wall time

use pico_tests::{Proc, fresh_instance, pico, workspace};
use std::time::{Duration, Instant};

fn run_report(instance: &str, report: &std::path::Path) -> Proc {
    let config = workspace().join("config").display().to_string();
    let scenario = workspace()
        .join("config/scenarios/escape-2019.toml")
        .display()
        .to_string();
    Proc::start_raw(
        "pico",
        &[
            "--config-dir",
            &config,
            "run",
            &scenario,
            "--set",
            "escape-wall-follower",
            "--instance",
            instance,
            "--report",
            report.to_str().unwrap(),
        ],
    )
}

/// The report without its wall-clock figures.
fn strip(mut r: serde_json::Value) -> serde_json::Value {
    r["wall_time_s"] = serde_json::Value::Null;
    r["command_latency_us"] = serde_json::Value::Null;
    r
}

#[test]
fn taps_attached_mid_run_do_not_change_a_lockstep_run() {
    let dir = std::env::temp_dir().join(format!("pico-tap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // Without taps.
    let (plain, tapped) = (dir.join("plain.json"), dir.join("tapped.json"));
    let a = fresh_instance("tap-a");
    let mut run = run_report(&a, &plain);
    assert!(run.wait(Duration::from_secs(120)).unwrap().success());
    // With an echo and a hz tap attached while it runs, and detached before it ends.
    let b = fresh_instance("tap-b");
    let mut run = run_report(&b, &tapped);
    let t0 = Instant::now();
    let (echo, hz) = loop {
        let (code, out, _) = pico(&[
            "tap",
            "echo",
            "drive/target",
            "mission/state",
            "--count",
            "25",
            "--instance",
            &b,
        ]);
        if code == Some(0) {
            let (_, hz, _) = pico(&["tap", "hz", "--rounds", "1", "--instance", &b]);
            break (out, hz);
        }
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "the tap never attached"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(run.wait(Duration::from_secs(120)).unwrap().success());
    assert_eq!(echo.lines().count(), 25, "{echo}");
    assert!(
        echo.lines()
            .all(|l| l.contains("drive/target") || l.contains("mission/state")),
        "{echo}"
    );
    assert!(hz.contains("sensors/scan"), "{hz}");
    let read = |p: &std::path::Path| {
        strip(serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap())
    };
    let (ra, rb) = (read(&plain), read(&tapped));
    assert_eq!(ra["outcome"], "success");
    assert_eq!(
        ra, rb,
        "the tapped run's report equals the plain run's, less wall time"
    );
}

#[test]
fn a_tap_without_a_running_set_says_so() {
    let instance = fresh_instance("tap-none");
    let (code, _, err) = pico(&["tap", "echo", "sensors/scan", "--instance", &instance]);
    assert_eq!(code, Some(1));
    assert!(err.contains("no running pico set found"), "{err}");
}
