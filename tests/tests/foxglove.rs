//! MCAP and Foxglove: a recording exported to MCAP and a run recorded as
//! MCAP, read by the `mcap` Python package (with its protobuf decoder), and
//! the live `pico tap foxglove` server, read by a WebSocket client written
//! against the protocol. Neither reader shares code with pico.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
#![allow(clippy::disallowed_methods)] // watchdogs bound waits by wall time

use pico_ipc_types::{Pose, RawScan, topics};
use pico_tap::recording::Reader;
use pico_tests::{
    Proc, arg, fresh_instance, pico, python_json, report_less_wall_time, run_scenario, scratch,
    start_run, stop, up, workspace,
};
use pico_world::report::Outcome;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};
use zerocopy::FromBytes;

/// Every channel an MCAP file of a hospital run holds, with its schema.
const CHANNELS: &[(&str, &str)] = &[
    ("/sensors/scan", "foxglove.LaserScan"),
    ("/perception/scan", "foxglove.LaserScan"),
    ("/sensors/odometry", "foxglove.PoseInFrame"),
    ("/sim/truth", "foxglove.PoseInFrame"),
    ("/sim/people", "foxglove.SceneUpdate"),
    ("/world/pose", "foxglove.PoseInFrame"),
    ("/tf", "foxglove.FrameTransforms"),
    ("/detection/features", "foxglove.SceneUpdate"),
    ("/perception/tracks", "foxglove.SceneUpdate"),
    ("/world/route", "foxglove.SceneUpdate"),
    ("/drive/target", "foxglove.PoseInFrame"),
    ("/mission/log", "foxglove.Log"),
    ("/sim/referee", "foxglove.Log"),
    ("/map", "foxglove.SceneUpdate"),
];

/// Which channels each recorded service feeds, one message per sample.
const FED: &[(&str, &[&str])] = &[
    ("sensors/scan", &["/sensors/scan"]),
    ("perception/scan", &["/perception/scan"]),
    ("sensors/odometry", &["/sensors/odometry"]),
    ("sim/truth", &["/sim/truth", "/sim/people"]),
    ("world/pose", &["/world/pose", "/tf"]),
    ("detection/features", &["/detection/features"]),
    ("perception/tracks", &["/perception/tracks"]),
    ("world/route", &["/world/route"]),
    ("drive/target", &["/drive/target"]),
    ("mission/state", &["/mission/log"]),
    ("sim/referee", &["/sim/referee"]),
    ("supervisor/alert", &["/supervisor/alert"]),
];

/// Samples per service of a recording, read by pico's own reader.
fn recorded_counts(recording: &Path) -> BTreeMap<String, u64> {
    let mut reader = Reader::open(recording).unwrap();
    let names: Vec<String> = reader
        .header()
        .services
        .iter()
        .map(|s| s.name.clone())
        .collect();
    let mut counts = BTreeMap::new();
    while let Some(r) = reader.next_record() {
        *counts
            .entry(names[usize::from(r.unwrap().service)].clone())
            .or_insert(0) += 1;
    }
    counts
}

/// The first sample of `service` in a recording.
fn first_sample(recording: &Path, service: &str) -> Vec<u8> {
    let mut reader = Reader::open(recording).unwrap();
    let index = reader
        .header()
        .services
        .iter()
        .position(|s| s.name == service)
        .unwrap();
    while let Some(r) = reader.next_record() {
        let r = r.unwrap();
        if usize::from(r.service) == index {
            return r.payload;
        }
    }
    panic!("no {service} in {}", recording.display());
}

fn count(summary: &Value, topic: &str) -> u64 {
    summary["channels"][topic]["count"].as_u64().unwrap_or(0)
}

/// Checks an MCAP file of a hospital run against its recording's counts.
fn check_channels(summary: &Value, recorded: &BTreeMap<String, u64>, sim_time_s: f64) {
    for (topic, schema) in CHANNELS {
        let ch = &summary["channels"][*topic];
        assert_eq!(ch["schema"], *schema, "{topic}: {ch}");
        assert_eq!(ch["message_encoding"], "protobuf", "{topic}");
        assert_eq!(
            ch["count"], ch["indexed_count"],
            "{topic}: the index agrees"
        );
    }
    for (service, topics) in FED {
        let n = recorded.get(*service).copied().unwrap_or(0);
        for topic in *topics {
            assert_eq!(
                count(summary, topic),
                n,
                "{topic} carries every {service} sample"
            );
        }
    }
    // The map, again every second of robot time.
    let maps = count(summary, "/map");
    assert!(
        maps as f64 >= sim_time_s.floor() && maps as f64 <= sim_time_s + 2.0,
        "{maps} maps over {sim_time_s} s"
    );
}

#[test]
fn an_exported_recording_reads_in_the_mcap_package_with_every_channel_count_and_value() {
    let dir = scratch();
    let recording = dir.join("run.picorec");
    let run = run_scenario(
        "hospital-2019-final.toml",
        &["--seed", "1", "--record", arg(&recording)],
    );
    assert_eq!(run.report.outcome, Outcome::Success, "{}", run.stdout);
    let mcap = dir.join("run.mcap");
    let (code, out, err) = pico(&["tap", "export", arg(&recording), "--mcap", arg(&mcap)]);
    assert_eq!(code, Some(0), "{out}{err}");
    assert!(out.contains("exported "), "{out}");

    let summary = python_json("mcap_summary.py", &[arg(&mcap)]);
    let recorded = recorded_counts(&recording);
    check_channels(&summary, &recorded, run.report.sim_time_s);
    let meta = &summary["metadata"]["pico"];
    assert!(
        meta["scenario"]
            .as_str()
            .unwrap()
            .ends_with("hospital-2019-final.toml"),
        "{meta}"
    );
    assert_eq!(meta["seed"], "1", "{meta}");

    // The first scan and pose, decoded from protobuf, are the recorded ones.
    let scan = RawScan::read_from_bytes(&first_sample(&recording, topics::SCAN.name)).unwrap();
    let first = &summary["first"]["/sensors/scan"];
    // (Each range is an f32 carried as a double; JSON's decimal text gives
    // the f32 back exactly.)
    let ranges: Vec<f32> = first["ranges"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_f64().unwrap() as f32)
        .collect();
    assert_eq!(
        ranges,
        scan.ranges_m[..scan.count as usize],
        "the scan's ranges, beam by beam"
    );
    assert_eq!(first["frame_id"], "pico");
    assert_eq!(first["stamp_ns"], scan.header.stamp_ns);
    assert_eq!(
        first["log_time"], scan.header.stamp_ns,
        "log time is robot time"
    );
    assert!((first["start_angle"].as_f64().unwrap() - scan.angle_min_rad as f64).abs() < 1e-9);
    let pose = Pose::read_from_bytes(&first_sample(&recording, topics::POSE.name)).unwrap();
    let p = &summary["first"]["/world/pose"];
    assert_eq!(p["frame_id"], "map");
    assert_eq!(
        (p["x"].as_f64(), p["y"].as_f64()),
        (Some(pose.x_m), Some(pose.y_m))
    );
    let yaw = 2.0 * p["qz"].as_f64().unwrap().atan2(p["qw"].as_f64().unwrap());
    assert!(
        (yaw - pose.yaw_rad).abs() < 1e-9,
        "{yaw} vs {}",
        pose.yaw_rad
    );
}

#[test]
fn export_refuses_a_damaged_recording_and_never_overwrites_a_file() {
    let dir = scratch();
    let recording = dir.join("run.picorec");
    let run = run_scenario(
        "escape-2019.toml",
        &["--set", "escape-wall-follower", "--record", arg(&recording)],
    );
    assert_eq!(run.report.outcome, Outcome::Success, "{}", run.stdout);
    let bytes = std::fs::read(&recording).unwrap();

    // An existing file is never overwritten.
    let taken = dir.join("taken.mcap");
    std::fs::write(&taken, b"mine").unwrap();
    let (code, _, err) = pico(&["tap", "export", arg(&recording), "--mcap", arg(&taken)]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("exists"), "{err}");
    assert_eq!(std::fs::read(&taken).unwrap(), b"mine");

    // A flipped byte: exit 2 naming the record, and no file made.
    let mut damaged = bytes.clone();
    let at = bytes.len() - 40;
    damaged[at] ^= 0x10;
    let bad = dir.join("bad.picorec");
    std::fs::write(&bad, &damaged).unwrap();
    let out_bad = dir.join("bad.mcap");
    let (code, _, err) = pico(&["tap", "export", arg(&bad), "--mcap", arg(&out_bad)]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains(": record ") && err.contains(" at byte "),
        "{err}"
    );
    assert!(
        !out_bad.exists(),
        "nothing is written for a damaged recording"
    );

    // A cut one exports its whole records, with a notice.
    let cut = dir.join("cut.picorec");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let out_cut = dir.join("cut.mcap");
    let (code, out, err) = pico(&["tap", "export", arg(&cut), "--mcap", arg(&out_cut)]);
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("notice: "), "{out}");
    let summary = python_json("mcap_summary.py", &[arg(&out_cut)]);
    let recorded = recorded_counts(&cut);
    assert_eq!(
        count(&summary, "/sensors/scan"),
        recorded["sensors/scan"],
        "{summary}"
    );
}

#[test]
fn a_run_recorded_straight_into_mcap_holds_every_tick() {
    let dir = scratch();
    let mcap = dir.join("run.mcap");
    let run = run_scenario(
        "hospital-2019-final.toml",
        &["--seed", "2", "--record", arg(&mcap)],
    );
    assert_eq!(run.report.outcome, Outcome::Success, "{}", run.stdout);
    // The lockstep simulator waits for the recorder: nothing is lost, however
    // loaded the machine.
    assert_eq!(run.report.recording, None, "{}", run.stdout);
    let summary = python_json("mcap_summary.py", &[arg(&mcap)]);
    assert_eq!(
        count(&summary, "/sensors/scan"),
        run.report.ticks + 1,
        "one scan per tick, ticks 0 to the last"
    );
    assert_eq!(count(&summary, "/world/pose"), count(&summary, "/tf"));
    assert_eq!(summary["metadata"]["pico"]["set"], "hospital");
}

/// Starts `pico tap foxglove --port 0` on `instance` once a set runs there;
/// the URL it serves.
fn serve(instance: &str) -> (Proc, String) {
    let t0 = Instant::now();
    loop {
        let config = workspace().join("config");
        let server = Proc::start_raw(
            "pico",
            &[
                "--config-dir",
                arg(&config),
                "tap",
                "foxglove",
                "--port",
                "0",
                "--instance",
                instance,
            ],
        );
        if let Some(line) = server.line_where(Duration::from_secs(20), |l| l.contains("ws://")) {
            let url = line
                .split_whitespace()
                .find(|w| w.starts_with("ws://"))
                .unwrap()
                .to_owned();
            return (server, url);
        }
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "the server never attached"
        );
        drop(server);
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_live_viewer_gets_the_scan_and_the_pose_at_the_robots_rate() {
    let instance = fresh_instance("fox-live");
    let set = up("hospital", &instance);
    let (mut server, url) = serve(&instance);
    let got = python_json(
        "foxglove_client.py",
        &[&url, "/sensors/scan", "/world/pose", "--count", "60"],
    );
    assert_eq!(got["subprotocol"], "foxglove.sdk.v1", "{got}");
    assert_eq!(
        got["advertised"]["/sensors/scan"]["schemaName"],
        "foxglove.LaserScan"
    );
    for topic in ["/sensors/scan", "/world/pose"] {
        let t = &got["topics"][topic];
        let n = t["count"].as_u64().unwrap();
        assert!(n >= 60, "{topic}: {t}");
        // As they arrive: the laser's 30 Hz (bounds wide for a loaded machine)…
        let rate = t["rate_hz"].as_f64().unwrap();
        assert!((20.0..45.0).contains(&rate), "{topic} at {rate} Hz: {t}");
        // …and by their robot time, one per tick: none lost on the way.
        let span = t["last_log_time"].as_u64().unwrap() - t["first_log_time"].as_u64().unwrap();
        let per_tick = span as f64 / (n - 1) as f64;
        assert!(
            (per_tick - 1e9 / 30.0).abs() < 3e6,
            "{topic}: {per_tick} ns apart: {t}"
        );
    }
    // The older subprotocol is refused at the handshake.
    let old = python_json(
        "foxglove_client.py",
        &[
            &url,
            "--only-handshake",
            "--subprotocol",
            "foxglove.websocket.v1",
        ],
    );
    assert_eq!(old["status"], 400, "{old}");
    // A page elsewhere may not read the robot (cross-site WebSocket); a
    // loopback page may.
    let handshake = |origin: &str| {
        python_json(
            "foxglove_client.py",
            &[
                &url,
                "--only-handshake",
                "--subprotocol",
                "foxglove.sdk.v1",
                "--origin",
                origin,
            ],
        )
    };
    let evil = handshake("http://evil.example");
    assert_eq!(evil["status"], 403, "{evil}");
    let local = handshake("http://localhost:3000");
    assert_eq!(local["status"], 101, "{local}");
    server.signal(libc::SIGINT);
    assert!(server.wait(Duration::from_secs(10)).unwrap().success());
    stop(&instance, set);
}

#[test]
fn a_viewer_that_floods_the_server_is_disconnected_and_logged_once() {
    let instance = fresh_instance("fox-flood");
    let set = up("hospital", &instance);
    let dir = scratch();
    let log = dir.join("server.log");
    let config = workspace().join("config");
    let mut server = std::process::Command::new(pico_tests::bin("pico"))
        .args([
            "--config-dir",
            arg(&config),
            "tap",
            "foxglove",
            "--port",
            "0",
        ])
        .args(["--instance", &instance])
        .stdout(std::process::Stdio::piped())
        .stderr(std::fs::File::create(&log).unwrap())
        .spawn()
        .unwrap();
    let mut first = String::new();
    std::io::BufRead::read_line(
        &mut std::io::BufReader::new(server.stdout.take().unwrap()),
        &mut first,
    )
    .unwrap();
    let url = first
        .split_whitespace()
        .find(|w| w.starts_with("ws://"))
        .unwrap()
        .to_owned();
    // The probe's frame: 200,000 subscriptions, 7.5 MB.
    let got = python_json("foxglove_client.py", &[&url, "--flood", "200000"]);
    assert_eq!(got["closed"], true, "{got}");
    assert!(got["bytes"].as_u64().unwrap() > 5_000_000, "{got}");
    // The server serves the next viewer as before.
    let next = python_json("foxglove_client.py", &[&url, "/world/pose", "--count", "5"]);
    assert!(
        next["topics"]["/world/pose"]["count"].as_u64().unwrap() >= 5,
        "{next}"
    );
    // SAFETY: kill with a pid and a valid signal.
    unsafe { libc::kill(server.id() as i32, libc::SIGINT) };
    let _ = server.wait();
    let said = std::fs::read_to_string(&log).unwrap();
    assert!(said.contains("disconnected"), "{said}");
    assert!(
        said.lines().count() < 20,
        "{} lines of log",
        said.lines().count()
    );
    stop(&instance, set);
}

#[test]
fn a_viewer_that_comes_and_goes_mid_run_leaves_a_lockstep_report_unchanged() {
    let dir = scratch();
    let run =
        |instance: &str, report: &Path| start_run("hospital-2019-final.toml", 4, instance, report);
    let (plain, watched) = (dir.join("plain.json"), dir.join("watched.json"));
    let a = fresh_instance("fox-a");
    assert!(
        run(&a, &plain)
            .wait(Duration::from_secs(300))
            .unwrap()
            .success()
    );
    let b = fresh_instance("fox-b");
    let mut set = run(&b, &watched);
    let (mut server, url) = serve(&b);
    let got = python_json(
        "foxglove_client.py",
        &[&url, "/sensors/scan", "--count", "20", "--seconds", "20"],
    );
    let mid_run = set.child.try_wait().unwrap().is_none();
    assert!(set.wait(Duration::from_secs(300)).unwrap().success());
    let _ = server.wait(Duration::from_secs(10));
    assert!(mid_run, "the viewer left before the run ended: {got}");
    let scans = &got["topics"]["/sensors/scan"];
    assert!(scans["count"].as_u64().unwrap() >= 20, "{got}");
    // Lockstep scans come one per tick of robot time, none skipped.
    let span = scans["last_log_time"].as_u64().unwrap() - scans["first_log_time"].as_u64().unwrap();
    let per = span as f64 / (scans["count"].as_u64().unwrap() - 1) as f64;
    assert!(
        (per - 1e9 / 30.0).abs() < 1e6,
        "{per} ns between scans: {got}"
    );
    assert_eq!(
        report_less_wall_time(&plain),
        report_less_wall_time(&watched),
        "the watched run's report equals the plain run's, less wall time"
    );
}
