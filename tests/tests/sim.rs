//! End-to-end tests of the simulator with real processes in lockstep (issue 3).
#![allow(clippy::unwrap_used, clippy::expect_used)] // failed expectations are failed tests

use pico_tests::{Proc, bin, fresh_instance, workspace};
use pico_world::report::{Outcome, Report};
use std::path::{Path, PathBuf};
use std::time::Duration;

const WATCHDOG: Duration = Duration::from_secs(60);

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pico-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn map(name: &str) -> String {
    workspace().join("maps").join(name).display().to_string()
}

/// Runs the sim in `instance` against a scripted driver until the referee ends
/// the run; returns the report JSON and the trace.
fn run_sim(instance: &str, scenario: &Path, drive: &[&str], tag: &str) -> (Report, String) {
    let report = scratch(&format!("{tag}.json"));
    let trace = scratch(&format!("{tag}.trace"));
    let mut args = vec!["drive"];
    args.extend_from_slice(drive);
    let _driver = Proc::start("pico-probe", instance, &args);
    let mut sim = Proc::start(
        "pico-sim",
        instance,
        &[
            "--scenario",
            scenario.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
            "--trace",
            trace.to_str().unwrap(),
        ],
    );
    let status = sim.wait(WATCHDOG).expect("the referee ends the run");
    assert!(status.success(), "pico-sim exit status {status:?}");
    let report: Report = serde_json::from_str(&std::fs::read_to_string(report).unwrap()).unwrap();
    (report, std::fs::read_to_string(trace).unwrap())
}

#[test]
fn driving_into_a_wall_in_lockstep_is_one_bump_at_the_wall() {
    let scenario = scratch("wall.toml");
    // Facing +y from (2.5, 2.0) in a room whose north wall is y = 4.
    std::fs::write(
        &scenario,
        format!(
            "name = \"wall\"\nchallenge = \"escape\"\nmap = \"{}\"\ntime_limit_s = 12\n[start]\nx = 2.5\ny = 2.0\nyaw = 1.5707963267948966\n[finish]\nsegment = [[8.5, 1.5], [8.5, 2.5]]\n[noise]\nprofile = \"clean\"\n",
            map("escape-2019.json")
        ),
    )
    .unwrap();
    let instance = fresh_instance("wall");
    let (report, trace) = run_sim(&instance, &scenario, &["--vx", "0.3"], "wall");
    assert_eq!(report.outcome, Outcome::Timeout);
    assert_eq!(report.ticks, 360);
    assert_eq!(report.late_ticks, 0, "every tick was answered in lockstep");
    assert_eq!(report.bumps, 1, "{report:#?}");
    let bump = &report.bump_list[0];
    let (x, y) = (bump.x_m, bump.y_m);
    // The front edge (0.175 m ahead of the centre) meets the wall at y = 4.
    assert!((x - 2.5).abs() < 1e-6, "{x}");
    assert!((y - (4.0 - 0.175)).abs() < 0.015, "{y}");
    assert_eq!(
        trace.lines().count(),
        361,
        "one trace line per tick, tick 0 included"
    );
    let last: serde_json::Value = serde_json::from_str(trace.lines().last().unwrap()).unwrap();
    assert!(
        (last["y_m"].as_f64().unwrap() - y).abs() < 0.015,
        "PICO stays at the wall"
    );
}

#[test]
fn the_same_seed_gives_the_same_report_and_trace_across_processes() {
    let scenario = scratch("det.toml");
    std::fs::write(
        &scenario,
        format!(
            "name = \"det\"\nchallenge = \"hospital\"\nmap = \"{}\"\ncabinets = [0, 1, 3]\ntime_limit_s = 15\n[start]\nyaw = \"random\"\n[[doors]]\nindex = 0\nclosed = true\n[[obstacles]]\npolygon = [[2.75, 2.6], [3.15, 2.6], [3.15, 3.3], [2.75, 3.3]]\njitter = 0.05\n[[people]]\nradius = 0.2\nspeed = 0.3\npath = [[4.0, 0.5], [4.0, 5.3]]\n",
            map("hospital-2019.json")
        ),
    )
    .unwrap();
    let runs: Vec<_> = (0..2)
        .map(|i| {
            let instance = fresh_instance("det");
            run_sim(
                &instance,
                &scenario,
                &["--vx", "0.25", "--wz", "0.3", "--stop-at", "200"],
                &format!("det{i}"),
            )
        })
        .collect();
    // Wall-clock figures differ from run to run; everything else may not.
    let strip = Report::without_wall_clock;
    assert_eq!(strip(runs[0].0.clone()), strip(runs[1].0.clone()));
    assert_eq!(runs[0].1, runs[1].1, "identical traces");
    assert_eq!(runs[0].0.ticks, 450);
}

#[test]
fn bad_input_exits_with_status_2_and_names_the_file_and_field() {
    let scenario = scratch("bad.toml");
    std::fs::write(
        &scenario,
        format!(
            "name = \"bad\"\nchallenge = \"hospital\"\nmap = \"{}\"\ncabinets = [0, 7]\n",
            map("hospital-2019.json")
        ),
    )
    .unwrap();
    let instance = fresh_instance("bad");
    let out = std::process::Command::new(bin("pico-sim"))
        .args([
            "--instance",
            &instance,
            "--scenario",
            scenario.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("bad.toml") && stderr.contains("cabinets[1]"),
        "{stderr}"
    );
    // Nothing was started: the instance holds no shared memory.
    let inst = pico_harness::Instance::new(&instance).unwrap();
    assert!(inst.shm_entries().is_empty(), "{:?}", inst.shm_entries());
}
