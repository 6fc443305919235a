//! The monitoring tap (issue 8): taps attach to a running lockstep hospital
//! run and detach again without changing it; a recorded run replayed through
//! perception, detection and the localiser gives the same features and
//! poses; a cut or damaged recording is read up to its last whole record or
//! refused at its first bad one.
#![allow(clippy::unwrap_used, clippy::expect_used)] // failed expectations are failed tests
#![allow(clippy::disallowed_methods)] // the watchdog is wall time

use pico_tests::{
    Proc, arg, fresh_instance, pico, report_less_wall_time, run_scenario, scenario_path, scratch,
    start_run, workspace,
};
use pico_world::report::Outcome;
use serde_json::Value;
use std::path::Path;
use std::time::{Duration, Instant};

fn read_json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

#[test]
fn taps_attached_mid_run_do_not_change_a_lockstep_hospital_run() {
    let dir = scratch();
    let run =
        |instance: &str, report: &Path| start_run("hospital-2019-final.toml", 3, instance, report);
    let (plain, tapped) = (dir.join("plain.json"), dir.join("tapped.json"));
    let a = fresh_instance("tap-a");
    assert!(
        run(&a, &plain)
            .wait(Duration::from_secs(300))
            .unwrap()
            .success()
    );

    // The same run with echo, hz and record attached while it runs, and
    // detached before it ends.
    let b = fresh_instance("tap-b");
    let mut set = run(&b, &tapped);
    let t0 = Instant::now();
    let echo = loop {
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
            break out;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "the tap never attached"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    let recording = dir.join("attached.picorec");
    let mut recorder = Proc::start_raw(
        "pico",
        &["tap", "record", arg(&recording), "--instance", &b],
    );
    let (_, hz, _) = pico(&["tap", "hz", "--rounds", "1", "--instance", &b]);
    recorder.signal(libc::SIGINT);
    let stopped = recorder.wait(Duration::from_secs(30)).unwrap();
    let detached_mid_run = set.child.try_wait().unwrap().is_none();
    assert!(set.wait(Duration::from_secs(300)).unwrap().success());

    assert!(
        detached_mid_run,
        "the taps were detached only after the run ended"
    );
    assert!(stopped.success(), "the recorder stops cleanly on SIGINT");
    assert_eq!(echo.lines().count(), 25, "{echo}");
    assert!(
        echo.lines()
            .all(|l| l.contains("drive/target") || l.contains("mission/state")),
        "{echo}"
    );
    assert!(
        hz.lines()
            .any(|l| l.starts_with("sensors/scan") && l.contains("pico.v1.RawScan")),
        "{hz}"
    );
    let (code, info, err) = pico(&["tap", "info", arg(&recording)]);
    assert_eq!(code, Some(0), "{err}");
    let scans: u64 = info
        .lines()
        .find_map(|l| l.strip_prefix("sensors/scan"))
        .and_then(|l| l.split_whitespace().last()?.parse().ok())
        .unwrap();
    assert!(scans > 10, "the attached recorder recorded scans: {info}");

    let (ra, rb) = (
        report_less_wall_time(&plain),
        report_less_wall_time(&tapped),
    );
    assert_eq!(ra.outcome, Outcome::Success);
    assert_eq!(
        ra, rb,
        "the tapped run's report equals the plain run's, less wall time"
    );
}

/// `pico tap replay RECORDING --report REPORT EXTRA…` in a fresh instance.
fn replay(
    recording: &Path,
    report: &Path,
    tag: &str,
    extra: &[&str],
) -> (Option<i32>, String, String) {
    let instance = fresh_instance(tag);
    let mut args = vec![
        "tap",
        "replay",
        arg(recording),
        "--report",
        arg(report),
        "--instance",
        &instance,
    ];
    args.extend_from_slice(extra);
    pico(&args)
}

/// The comparison of `service` in a replay's report: (recorded, replayed, equal, different, missing).
fn compared(report: &Value, service: &str) -> (u64, u64, u64, u64, u64) {
    let c = &report["compared"][service];
    let n = |k: &str| {
        c[k].as_u64()
            .unwrap_or_else(|| panic!("{service}.{k} in {report}"))
    };
    (
        n("recorded"),
        n("replayed"),
        n("equal"),
        n("different"),
        n("missing"),
    )
}

const LIVE: [&str; 4] = [
    "perception/scan",
    "perception/odometry",
    "detection/features",
    "world/pose",
];

#[test]
fn a_recorded_run_replays_to_the_same_features_and_poses() {
    let dir = scratch();
    let recording = dir.join("run.picorec");
    let run = run_scenario(
        "hospital-2019-final.toml",
        &[
            "--seed",
            "2",
            "--cabinets",
            "0",
            "--record",
            arg(&recording),
        ],
    );
    assert_eq!(run.report.outcome, Outcome::Success, "{}", run.stdout);
    let ticks = run.report.ticks;

    // Replayed in lockstep through the same processes: the same outputs.
    let report = dir.join("same.json");
    let (code, out, err) = replay(&recording, &report, "replay", &[]);
    assert_eq!(code, Some(0), "{out}{err}");
    let same = read_json(&report);
    for service in LIVE {
        let (recorded, replayed, equal, different, missing) = compared(&same, service);
        assert!(
            recorded + 1 >= ticks,
            "{service}: {recorded} of {ticks} ticks recorded"
        );
        assert_eq!(
            (replayed, equal, different, missing),
            (recorded, recorded, 0, 0),
            "{service}: {out}"
        );
    }
    assert_eq!(same["late_ticks"], 0, "{out}");

    // Another localiser on the same laser data: the check notices.
    let report = dir.join("particles.json");
    let (code, out, err) = replay(
        &recording,
        &report,
        "replay-p",
        &["--localiser", "particles"],
    );
    assert_eq!(code, Some(1), "{out}{err}");
    let other = read_json(&report);
    let (_, replayed, _, different, _) = compared(&other, "world/pose");
    assert!(replayed > 0 && different > 0, "{out}");
    let (recorded, _, equal, _, _) = compared(&other, "detection/features");
    assert_eq!(
        equal, recorded,
        "features do not depend on the localiser: {out}"
    );
}

#[test]
fn laser_data_recorded_in_real_time_replays_to_the_same_features() {
    // The seed team's way: record on the robot in real time, test feature
    // recognition offline. `perceive` is the base with perception and
    // detection; the recorder attaches to it like any tap.
    let dir = scratch();
    let instance = fresh_instance("perceive");
    let mut set = Proc::start_raw(
        "pico",
        &[
            "--config-dir",
            arg(&workspace().join("config")),
            "up",
            "perceive",
            "--instance",
            &instance,
        ],
    );
    let recording = dir.join("laser.picorec");
    let t0 = Instant::now();
    loop {
        let (code, out, err) = pico(&[
            "tap",
            "record",
            arg(&recording),
            "--seconds",
            "2",
            "--instance",
            &instance,
        ]);
        if code == Some(0) {
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(60), "{out}{err}");
        std::thread::sleep(Duration::from_millis(50));
    }
    set.signal(libc::SIGTERM);
    assert!(set.wait(Duration::from_secs(30)).unwrap().success());
    let (_, info, _) = pico(&["tap", "info", arg(&recording)]);
    assert!(
        info.contains("hospital-2019-final.toml"),
        "the scenario comes from the set: {info}"
    );

    // In lockstep: every recorded conditioned scan and feature set again.
    let report = dir.join("lockstep.json");
    let (code, out, err) = replay(&recording, &report, "replay-rt", &[]);
    assert!(matches!(code, Some(0 | 1)), "{out}{err}");
    let r = read_json(&report);
    for service in ["perception/scan", "detection/features"] {
        let (recorded, _, equal, different, missing) = compared(&r, service);
        assert!(recorded > 20, "{service}: {out}");
        assert_eq!(
            (equal, different, missing),
            (recorded, 0, 0),
            "{service}: {out}"
        );
    }
    // There was no localiser: its poses are replayed but not compared, and
    // awaited all the same, one per feature set.
    let (recorded, replayed, _, different, _) = compared(&r, "world/pose");
    assert_eq!((recorded, different), (0, 0), "{out}");
    assert_eq!(replayed, compared(&r, "detection/features").1, "{out}");
    assert_eq!(r["late_ticks"], 0, "{out}");

    // In real time at 4× the robot's pace.
    let report = dir.join("realtime.json");
    let (code, out, err) = replay(&recording, &report, "replay-rt4", &["--speed", "4"]);
    assert!(matches!(code, Some(0 | 1)), "{out}{err}");
    let (recorded, replayed, _, _, _) = compared(&read_json(&report), "perception/scan");
    assert!(replayed > recorded / 2, "{out}");
}

/// The middle byte of the payload of the record that holds byte `near` of a
/// recording, walking the records as the format lays them out (a 16-byte head
/// with the payload length at bytes 4..8, the payload, a 4-byte CRC).
fn payload_byte_near(bytes: &[u8], near: usize) -> usize {
    let word = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
    let mut offset = 16 + word(12) + 4;
    loop {
        let len = word(offset + 4);
        let end = offset + 16 + len + 4;
        if end > near {
            return offset + 16 + len / 2;
        }
        offset = end;
    }
}

#[test]
fn a_cut_or_corrupted_recording_gives_a_clear_error_at_its_first_bad_record() {
    let dir = scratch();
    let recording = dir.join("run.picorec");
    let run = run_scenario(
        "escape-2019.toml",
        &["--set", "escape-wall-follower", "--record", arg(&recording)],
    );
    assert_eq!(run.report.outcome, Outcome::Success, "{}", run.stdout);
    let bytes = std::fs::read(&recording).unwrap();
    let (code, whole, err) = pico(&["tap", "info", arg(&recording)]);
    assert_eq!(code, Some(0), "{err}");
    assert!(!whole.contains("notice"), "{whole}");

    // Cut inside a record in the middle: read up to the last whole record,
    // with a notice.
    let cut = dir.join("cut.picorec");
    let inside = payload_byte_near(&bytes, bytes.len() / 2);
    std::fs::write(&cut, &bytes[..inside]).unwrap();
    let (code, out, err) = pico(&["tap", "info", arg(&cut)]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        out.contains("notice: ") && out.contains("the file ends inside record "),
        "{out}"
    );
    // … and replays: the recorded outputs it holds come out again (a tick
    // the cut leaves half of is published but not compared).
    let (code, out, err) = replay(&cut, &dir.join("cut.json"), "replay-cut", &[]);
    assert_eq!(code, Some(0), "{out}{err}");

    // One flipped byte in the payload of the record in the middle: an error
    // naming the record and its offset, at or just before the damage; replay
    // refuses before starting. (A byte of a record's head fails earlier
    // checks: the unit tests of the format cover those.)
    let at = payload_byte_near(&bytes, bytes.len() / 2);
    let mut damaged = bytes.clone();
    damaged[at] ^= 0x10;
    let bad = dir.join("bad.picorec");
    std::fs::write(&bad, &damaged).unwrap();
    for command in ["info", "replay"] {
        let (code, out, err) = pico(&["tap", command, arg(&bad)]);
        assert_eq!(code, Some(2), "{command}: {out}{err}");
        assert!(!out.contains("pico tap replay:"), "nothing started: {out}");
        let offset: usize = err
            .split(" at byte ")
            .nth(1)
            .and_then(|r| r.split(':').next()?.parse().ok())
            .unwrap_or_else(|| panic!("{command}: no record offset in {err}"));
        assert!(
            err.contains(&format!("{}: record ", arg(&bad))) && err.contains("CRC mismatch"),
            "{err}"
        );
        assert!(
            offset <= at && at - offset < 20_000,
            "byte {at} is in the record at {offset}: {err}"
        );
    }

    // Not a recording at all.
    let (code, _, err) = pico(&[
        "tap",
        "info",
        arg(&workspace().join("config/sets/replay.toml")),
    ]);
    assert_eq!(code, Some(2));
    assert!(err.contains("not a pico recording"), "{err}");
}

#[test]
fn a_tap_without_a_running_set_says_so() {
    let instance = fresh_instance("tap-none");
    let (code, _, err) = pico(&["tap", "echo", "sensors/scan", "--instance", &instance]);
    assert_eq!(code, Some(1));
    assert!(err.contains("no running pico set found"), "{err}");
}

#[test]
fn a_recording_never_overwrites_a_file() {
    let dir = scratch();
    let existing = dir.join("kept.picorec");
    std::fs::write(&existing, b"precious").unwrap();
    let (code, _, err) = pico(&[
        "run",
        &scenario_path("escape-2019.toml"),
        "--record",
        arg(&existing),
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("exists"), "{err}");
    assert_eq!(std::fs::read(&existing).unwrap(), b"precious");
}

#[test]
fn the_graph_of_every_shipped_set_prints_and_a_bad_set_is_refused() {
    let (code, out, err) = pico_tests::pico(&["tap", "graph", "--set", "hospital"]);
    assert_eq!(code, Some(0), "{out}{err}");
    for edge in [
        "planner            -> mission (hospital)  world/route          previous tick",
        "drive              -> sim                 base/command         previous tick",
        "mission (hospital) -> drive               drive/target         trigger",
    ] {
        assert!(out.contains(edge), "{edge:?} not in\n{out}");
    }
    assert!(
        !out.lines()
            .any(|l| l.contains(" -> ") && l.contains("sim/truth")),
        "{out}"
    );
    let (code, dot, err) = pico_tests::pico(&["tap", "graph", "--set", "escape", "--dot"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(dot.starts_with("digraph \"escape\""), "{dot}");
    assert!(
        dot.contains("\"drive\" -> \"sim\" [label=\"base/command\\nprevious tick\", style=dashed]"),
        "{dot}"
    );
    // A set with two localisers: refused, exit 2, the reason said.
    let dir = tempfile::tempdir().unwrap();
    let sets = pico_tests::workspace().join("config/sets");
    let mut text = std::fs::read_to_string(sets.join("escape.toml")).unwrap();
    text.push_str("\n[[worker]]\nname = \"second\"\nbinary = \"pico-localiser\"\nargs = [\"--variant\", \"odometry\"]\n");
    let bad = dir.path().join("two.toml");
    std::fs::write(&bad, text).unwrap();
    let (code, _, err) = pico_tests::pico(&["tap", "graph", "--set", bad.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("world/pose has 2 publishers"), "{err}");
}
