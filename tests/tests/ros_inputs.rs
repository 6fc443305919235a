//! What the robot's ROS 1 side takes in, through a real ROS 1 master: Debian's `roscore`, the
//! simulated PICO served on ROS by `pico-ros-robot` (its referee judges),
//! and the hospital set driving it through `pico-base-ros`; checked with
//! `rostopic`, which nobody here wrote. `scripts/system-deps --ros` (run by
//! `.ci/run`) installs them.
// Tests time their watchdogs by the wall clock.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::disallowed_methods)]

mod ros_common;

use pico_tests::ros2::base_says;
use pico_tests::{Proc, config, fresh_instance, pico, workspace};
use ros_common::*;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn scans_at_1_khz_keep_drive_within_its_limits_and_change_nothing_else() {
    let core = Roscore::start();
    let (w, r) = (fresh_instance("rosw"), fresh_instance("rosr"));
    let dir = tempfile::tempdir().unwrap();
    // The simulated PICO gives one real scan and odometry, then goes; a
    // robot whose laser runs at 1 kHz republishes them.
    let mut sim = world(
        &core,
        "hospital-2019-open.toml",
        &["0"],
        &w,
        &dir.path().join("report.json"),
    );
    let mut fast = Command::new("/usr/bin/python3")
        .arg(workspace().join("tests/py/ros_fast_laser.py"))
        .args(["1000", "6"])
        .envs(core.env())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut said = std::io::BufReader::new(fast.stdout.take().unwrap());
    let mut line = String::new();
    std::io::BufRead::read_line(&mut said, &mut line).unwrap();
    assert_eq!(line.trim(), "captured");
    sim.signal(libc::SIGINT);
    assert!(sim.wait(Duration::from_secs(20)).is_some());
    let up = robot(&core, &["0"], &r);
    assert!(
        base_says(&r, "running", Duration::from_secs(60)),
        "{}",
        status(&r)
    );
    let files: Vec<_> = ["base/command", "supervisor/alert", "mission/state"]
        .iter()
        .map(|s| (s, dir.path().join(format!("{}.jsonl", s.replace('/', "-")))))
        .collect();
    let taps: Vec<Echo> = files.iter().map(|(s, f)| tap_into(&r, s, f)).collect();
    std::io::Write::write_all(fast.stdin.as_mut().unwrap(), b"go\n").unwrap();
    line.clear();
    std::io::BufRead::read_line(&mut said, &mut line).unwrap();
    let _ = fast.wait();
    drop(taps);
    let rate: f64 = line.trim().strip_prefix("rate ").unwrap().parse().unwrap();
    assert!(rate > 500.0, "the laser reached only {rate} Hz");
    // Drive's commands, by their ticks' times: within drive's limits
    // (0.8 m/s² and 2.5 rad/s² by default) above the static-friction lift
    // (0.035 m/s, 0.025 rad/s), where the S-curves rule.
    let text = std::fs::read_to_string(&files[0].1).unwrap();
    let mut cmds: Vec<(f64, [f64; 2])> = text
        .lines()
        .filter_map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).ok()?;
            let s = &v["sample"];
            Some((
                s["header"]["t_s"].as_f64()?,
                [s["vx_mps"].as_f64()?, s["wz_radps"].as_f64()?],
            ))
        })
        .collect();
    cmds.sort_by(|a, b| a.0.total_cmp(&b.0));
    cmds.dedup_by(|a, b| a.0 == b.0);
    assert!(cmds.len() > 200, "{} commands", cmds.len());
    let mut peak = [0.0f64; 2];
    let mut judged = 0;
    for p in cmds.windows(2) {
        let dt = p[1].0 - p[0].0;
        for (k, (lift, limit)) in [(0.035, 0.8), (0.025, 2.5)].into_iter().enumerate() {
            let (a, b) = (p[0].1[k], p[1].1[k]);
            if a.abs() >= lift && b.abs() >= lift && a.signum() == b.signum() {
                let acc = (b - a).abs() / dt;
                assert!(acc <= limit * 1.05 + 1e-6, "{acc} over {dt} s: {p:?}");
                peak[k] = peak[k].max(acc);
                judged += usize::from(acc > 0.0);
            }
        }
    }
    assert!(
        judged > 20,
        "drive hardly moved PICO: {judged} changes judged"
    );
    eprintln!(
        "laser at {rate:.0} Hz: {} commands seen, peak acceleration {:.2} m/s², {:.2} rad/s²",
        cmds.len(),
        peak[0],
        peak[1]
    );
    let alerts = std::fs::read_to_string(&files[1].1).unwrap();
    assert!(!alerts.contains("escalating"), "{alerts}");
    let states = std::fs::read_to_string(&files[2].1).unwrap();
    assert!(!states.contains("Unstick"), "{states}");
    pico_tests::stop(&r, up);
}

#[test]
fn a_second_commander_on_the_command_topic_is_noticed_and_reported() {
    let core = Roscore::start();
    let pair = Pair::start(&core, "hospital-2019-open.toml", &["0", "1", "2"]);
    let r = pair.r.name().to_owned();
    let csv = pair.dir.path().join("cmd.csv");
    let _echo = echo_csv(&core, "/pico/cmd_vel", &csv);
    wait_for_driving(&csv);
    assert!(
        base_says(&r, "running", Duration::from_secs(5)),
        "{}",
        status(&r)
    );
    // Someone else commands the robot too.
    let mut rival = core
        .tool("rostopic")
        .args([
            "pub",
            "-r",
            "1",
            "/pico/cmd_vel",
            "geometry_msgs/Twist",
            "{}",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    assert!(
        base_says(&r, "degraded", Duration::from_secs(10)),
        "a second publisher went unnoticed: {}",
        status(&r)
    );
    // Stopped as a user stops it (Ctrl-C), it unregisters; a SIGKILLed node
    // stays listed by a ROS 1 master until `rosnode cleanup`.
    // SAFETY: kill with a pid and a valid signal.
    unsafe { libc::kill(rival.id() as i32, libc::SIGINT) };
    let _ = rival.wait();
    assert!(
        base_says(&r, "running", Duration::from_secs(10)),
        "{}",
        status(&r)
    );
    pair.stop();
}

#[test]
fn scans_stamped_far_in_the_future_or_the_past_change_nothing() {
    let core = Roscore::start();
    let mut pair = Pair::start(&core, "hospital-2019-open.toml", &["0"]);
    let r = pair.r.name().to_owned();
    let csv = pair.dir.path().join("cmd.csv");
    let _echo = echo_csv(&core, "/pico/cmd_vel", &csv);
    wait_for_driving(&csv);
    let (alerts, states) = (
        pair.dir.path().join("alerts.jsonl"),
        pair.dir.path().join("states.jsonl"),
    );
    let taps = (
        tap_into(&r, "supervisor/alert", &alerts),
        tap_into(&r, "mission/state", &states),
    );
    // One scan from 2038, one from 1970, among the robot's own.
    let ranges = vec!["2.0"; 1000].join(", ");
    for secs in [2_147_483_000u64, 1] {
        let scan = format!(
            "{{header: {{stamp: {{secs: {secs}, nsecs: 0}}, frame_id: laser}}, angle_min: -2.0, angle_max: 2.0, angle_increment: 0.004, range_min: 0.01, range_max: 10.0, ranges: [{ranges}]}}"
        );
        let sent = core
            .tool("rostopic")
            .args(["pub", "-1", "/pico/laser", "sensor_msgs/LaserScan", &scan])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .unwrap();
        assert!(sent.success());
    }
    let rep = pair.report();
    assert_eq!(rep["bumps"], 0);
    drop(taps);
    let alerts = std::fs::read_to_string(&alerts).unwrap();
    assert!(
        !alerts.contains("escalating") && !alerts.contains("stood still"),
        "the stamps made the watch think PICO stood still: {alerts}"
    );
    let states = std::fs::read_to_string(&states).unwrap();
    assert!(
        states.contains("cabinet 0"),
        "the tap heard the mission: {states}"
    );
    assert!(!states.contains("Unstick"), "{states}");
    pair.stop();
}

#[test]
fn a_wider_laser_published_with_rostopic_reaches_perception() {
    let core = Roscore::start();
    let r = fresh_instance("rosp");
    let config = config();
    let uri = core.uri();
    let up = Proc::start_env(
        "pico",
        &[
            "--config-dir",
            &config,
            "up",
            "perceive-robot",
            "--instance",
            &r,
            "--master",
            &uri,
        ],
        &[],
    );
    let t0 = Instant::now();
    while pico(&["status", "--instance", &r]).0 != Some(0) && t0.elapsed() < Duration::from_secs(30)
    {
        std::thread::sleep(Duration::from_millis(100));
    }
    // The real PICO's Hokuyo: 1081 beams over ±2.35 rad; the first 100 see
    // nothing (below range_min).
    let ranges: Vec<String> = (0..1081)
        .map(|i| {
            if i < 100 {
                "0.0".to_owned()
            } else {
                "2.0".to_owned()
            }
        })
        .collect();
    let scan = format!(
        "{{header: {{stamp: now, frame_id: laser}}, angle_min: -2.35, angle_max: 2.35, angle_increment: {}, range_min: 0.01, range_max: 10.0, ranges: [{}]}}",
        4.7 / 1080.0,
        ranges.join(", ")
    );
    let mut pubs: Vec<Child> = [
        (
            "/pico/odom",
            "nav_msgs/Odometry",
            "{header: {stamp: now}, pose: {pose: {orientation: {w: 1.0}}}}".to_owned(),
        ),
        ("/pico/laser", "sensor_msgs/LaserScan", scan),
    ]
    .into_iter()
    .map(|(topic, ty, msg)| {
        core.tool("rostopic")
            .args(["pub", "-r", "20", topic, ty, &msg])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap()
    })
    .collect();
    let echo = |service: &str| pico_tests::tap_sample(&r, service);
    let raw = echo("sensors/scan");
    assert_eq!(raw["beams"], 541, "{raw}");
    assert!(
        (raw["angle_min_rad"].as_f64().unwrap() + 2.35).abs() < 1e-5,
        "{raw}"
    );
    let inc = raw["angle_increment_rad"].as_f64().unwrap();
    assert!((inc - 2.0 * 4.7 / 1080.0).abs() < 1e-6, "{raw}");
    let seen = echo("perception/scan");
    // Beams 0-99 make groups 0-49: no return; the other 491 are points.
    assert_eq!(
        (seen["points"].as_u64(), seen["filtered"].as_u64()),
        (Some(491), Some(50)),
        "{seen}"
    );
    for p in &mut pubs {
        let _ = p.kill();
        let _ = p.wait();
    }
    pico_tests::stop(&r, up);
}
