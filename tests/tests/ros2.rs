//! The robot's side over ROS 2 DDS: the simulated PICO served on ROS 2 by
//! `pico-ros-robot` (its referee judges) and the robot sets driving it
//! through `pico-base-ros`, every process inside a private network
//! namespace with only `lo`, so that nothing reaches beyond this machine.
//! Checked with Eclipse Cyclone DDS (`tests/py/dds_peer.py`, the
//! `cyclonedds` Python binding), which nobody here wrote. Needs root for
//! the namespace (CI runs as root).
// Tests time their watchdogs by the wall clock.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::disallowed_methods)]

use pico_tests::{NetNs, Proc, config, fresh_instance, scenario_path, test_python, workspace};
use std::time::{Duration, Instant};

/// The Cyclone DDS peer in `mode` for `seconds`, inside `ns`, once its
/// readers and writers exist.
fn peer(ns: &NetNs, mode: &str, seconds: u32) -> Proc {
    let mut c = ns.command(test_python());
    c.arg(workspace().join("tests/py/dds_peer.py"))
        .args([mode, &seconds.to_string()]);
    let p = Proc::spawn(c);
    let ready = p
        .line(Duration::from_secs(60))
        .expect("the Cyclone peer starts");
    assert!(ready.contains("ready"), "{ready}");
    p
}

/// Every JSON line the peer printed until `quiet` passes without one.
fn heard(p: &Proc, quiet: Duration) -> Vec<serde_json::Value> {
    std::iter::from_fn(|| p.line(quiet))
        .filter_map(|l| serde_json::from_str(&l).ok())
        .collect()
}

/// The Twists among `lines`: (vx, vy, wz).
fn twists(lines: &[serde_json::Value]) -> Vec<[f64; 3]> {
    lines
        .iter()
        .filter(|v| v["topic"] == "cmd_vel")
        .map(|v| ["vx", "vy", "wz"].map(|k| v[k].as_f64().unwrap()))
        .collect()
}

/// `pico ARGS` inside `ns`.
fn pico_in(ns: &NetNs, args: &[&str]) -> Proc {
    let mut c = ns.bin("pico");
    c.args(["--config-dir", &config()]).args(args);
    Proc::spawn(c)
}

/// The simulated PICO on ROS 2 (`pico run SCENARIO --set ros2-sim`) and
/// a robot set driving it (`pico up SET --robot pico-ros2`), inside a
/// namespace.
struct Pair {
    sim: Proc,
    robot: Proc,
    /// The robot set's instance.
    r: pico_tests::TestInstance,
    _w: pico_tests::TestInstance,
    dir: tempfile::TempDir,
}

impl Pair {
    fn start(ns: &NetNs, scenario: &str, set: &str, run_extra: &[&str], up_extra: &[&str]) -> Pair {
        let (w, r) = (fresh_instance("r2w"), fresh_instance("r2r"));
        let dir = tempfile::tempdir().unwrap();
        let report = dir.path().join("report.json");
        let path = scenario_path(scenario);
        let mut run = vec![
            "run",
            &path,
            "--set",
            "ros2-sim",
            "--realtime",
            "--instance",
            &w,
            "--report",
            report.to_str().unwrap(),
        ];
        let mut up = vec!["up", set, "--robot", "pico-ros2", "--instance", &r];
        run.extend_from_slice(run_extra);
        up.extend_from_slice(up_extra);
        let sim = pico_in(ns, &run);
        let robot = pico_in(ns, &up);
        Pair {
            sim,
            robot,
            r,
            _w: w,
            dir,
        }
    }

    /// Waits for the run's end, stops the robot set and returns the report.
    fn report(mut self) -> serde_json::Value {
        let status = self
            .sim
            .wait(Duration::from_secs(300))
            .expect("the run ends");
        pico_tests::stop(&self.r, self.robot);
        let path = self.dir.path().join("report.json");
        serde_json::from_str(
            &std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{status:?}: {e}")),
        )
        .unwrap()
    }
}

/// The run of `scenario` through ROS 2 driven by `set`; its report.
fn judged_run(
    ns: &NetNs,
    scenario: &str,
    set: &str,
    run_extra: &[&str],
    up_extra: &[&str],
) -> serde_json::Value {
    Pair::start(ns, scenario, set, run_extra, up_extra).report()
}

/// The 2019 map and point map, for `pico up hospital-robot`.
fn hospital_files() -> (String, String) {
    let f = |p: &str| workspace().join(p).display().to_string();
    (
        f("maps/hospital-2019.json"),
        f("maps/hospital-2019.points.json"),
    )
}

/// The wall clock in seconds, as the peer stamps what it hears.
fn wall_s() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64()
}

/// Reads the peer's lines for `d`, adding them to `into`.
fn pump(p: &Proc, into: &mut Vec<serde_json::Value>, d: Duration) {
    let t0 = Instant::now();
    while t0.elapsed() < d {
        if let Some(l) = p.line(Duration::from_millis(20))
            && let Ok(v) = serde_json::from_str(&l)
        {
            into.push(v);
        }
    }
}

/// Reads the peer's lines until a Twist moves PICO.
fn until_driving(p: &Proc, into: &mut Vec<serde_json::Value>) {
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(90) {
        pump(p, into, Duration::from_millis(100));
        if into
            .iter()
            .rev()
            .take(5)
            .any(|v| v["topic"] == "cmd_vel" && v["vx"].as_f64().unwrap().abs() > 0.05)
        {
            return;
        }
    }
    panic!("PICO never drove");
}

fn assert_clean_success(rep: &serde_json::Value) {
    assert_eq!(rep["outcome"], "success", "{rep:#}");
    assert_eq!(rep["bumps"], 0, "{rep:#}");
}

#[test]
fn the_open_hospital_through_ros2_dds_and_cyclone_hears_the_topics_and_the_nodes() {
    let ns = NetNs::start();
    let listener = peer(&ns, "listen", 600);
    let (map, pm) = hospital_files();
    let t0 = Instant::now();
    let rep = judged_run(
        &ns,
        "hospital-2019-open.toml",
        "hospital-robot",
        &["--cabinets", "0"],
        &["--map", &map, "--pointmap", &pm, "--cabinets", "0"],
    );
    assert_clean_success(&rep);
    std::thread::sleep(Duration::from_millis(500));
    listener.signal(libc::SIGINT);
    let lines = heard(&listener, Duration::from_secs(10));
    let tw = twists(&lines);
    assert!(tw.len() > 100, "{} twists in {:?}", tw.len(), t0.elapsed());
    assert!(
        tw.iter().all(|t| t[0].abs() <= 0.5 + 1e-9
            && t[1].abs() <= 0.5 + 1e-9
            && t[2].abs() <= 1.2 + 1e-9),
        "a Twist beyond the profile's caps"
    );
    assert!(tw.iter().any(|t| t[0].abs() > 0.2), "PICO never drove");
    assert_eq!(
        tw.last(),
        Some(&[0.0; 3]),
        "the stopped bridge's last word is zero"
    );
    // The rate while driving: one Twist a tick, 30 Hz.
    let times: Vec<f64> = lines
        .iter()
        .filter(|v| v["topic"] == "cmd_vel" && v["vx"].as_f64().unwrap().abs() > 0.05)
        .map(|v| v["t"].as_f64().unwrap())
        .collect();
    let (first, last) = (times[0], times[times.len() - 1]);
    let all_between = lines
        .iter()
        .filter(|v| v["topic"] == "cmd_vel")
        .filter(|v| (first..=last).contains(&v["t"].as_f64().unwrap()))
        .count();
    let hz = (all_between - 1) as f64 / (last - first);
    assert!((25.0..=35.0).contains(&hz), "Twists at {hz:.1} Hz");
    eprintln!("Twists at {hz:.1} Hz while driving, {} in all", tw.len());
    let laser = lines
        .iter()
        .find(|v| v["topic"] == "laser")
        .expect("a scan heard");
    assert_eq!(laser["beams"], 1000, "{laser}");
    assert!(
        laser["sec"].as_i64().unwrap() > 1_600_000_000,
        "stamped by the wall clock: {laser}"
    );
    assert!(lines.iter().any(|v| v["topic"] == "odom"));
    // What `ros2 node list` reads: each node with its readers and writers
    // (the bridge: laser and odometry in; command and speech out).
    let node = |name: &str| {
        lines
            .iter()
            .filter(|v| v["topic"] == "nodes" && v["node"] == name)
            .map(|v| {
                (
                    v["readers"].as_u64().unwrap(),
                    v["writers"].as_u64().unwrap(),
                )
            })
            .max()
    };
    let (readers, writers) = node("/pico_base").expect("ros2 node list would lack /pico_base");
    assert!(
        readers >= 2 && writers >= 2,
        "{readers} readers, {writers} writers"
    );
    assert!(node("/pico_simulated_robot").is_some());
    // Without `rt/`, or with another type name, nothing matches.
    let controls = lines
        .iter()
        .find(|v| v["topic"] == "controls")
        .expect("the controls' counts");
    assert_eq!(
        (
            controls["no_prefix"].as_u64(),
            controls["wrong_type"].as_u64()
        ),
        (Some(0), Some(0)),
        "{controls}"
    );
}

#[test]
fn an_escape_room_through_ros2_dds() {
    let ns = NetNs::start();
    let rep = judged_run(&ns, "escape-2019.toml", "escape-robot", &[], &[]);
    assert_clean_success(&rep);
}

/// Whether the `base` line of `pico status` says `state` within `within`.
fn base_says(instance: &str, state: &str, within: Duration) -> bool {
    let t0 = Instant::now();
    while t0.elapsed() < within {
        let (_, out, _) = pico_tests::pico(&["status", "--instance", instance]);
        if out
            .lines()
            .any(|l| l.starts_with("base") && l.contains(state))
        {
            return true;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    false
}

#[test]
fn a_cyclone_dds_robot_s_best_effort_laser_reaches_perception_and_its_leaving_and_return_are_noticed()
 {
    let ns = NetNs::start();
    // The robot leaves the domain after 15 s (a participant's goodbye).
    let mut robot = peer(&ns, "robot", 15);
    let r = fresh_instance("r2p");
    let up = pico_in(
        &ns,
        &[
            "up",
            "perceive-robot",
            "--robot",
            "pico-ros2",
            "--instance",
            &r,
        ],
    );
    let t0 = Instant::now();
    while pico_tests::pico(&["status", "--instance", &r]).0 != Some(0)
        && t0.elapsed() < Duration::from_secs(30)
    {
        std::thread::sleep(Duration::from_millis(100));
    }
    // 1081 beams over ±2.35 rad: decimated by two into the contract.
    let raw = pico_tests::tap_sample(&r, "sensors/scan");
    assert_eq!(raw["beams"], 541, "{raw}");
    let seen = pico_tests::tap_sample(&r, "perception/scan");
    // Beams 0-99 make groups 0-49: no return; the other 491 are points.
    assert_eq!(
        (seen["points"].as_u64(), seen["filtered"].as_u64()),
        (Some(491), Some(50)),
        "{seen}"
    );
    assert!(base_says(&r, "running", Duration::from_secs(10)));
    let tw = twists(&heard(&robot, Duration::from_secs(20)));
    assert!(!tw.is_empty(), "the robot heard no Twist");
    assert!(tw.iter().all(|t| *t == [0.0; 3]), "nothing drives: {tw:?}");
    robot
        .wait(Duration::from_secs(30))
        .expect("the robot leaves");
    assert!(
        base_says(&r, "degraded", Duration::from_secs(20)),
        "the bridge never noticed the robot leave"
    );
    // Back: a new robot on the same topics, and the bridge runs again.
    let back = peer(&ns, "robot", 60);
    assert!(
        base_says(&r, "running", Duration::from_secs(20)),
        "the bridge never noticed the robot come back"
    );
    let mut lines = Vec::new();
    pump(&back, &mut lines, Duration::from_secs(1));
    let tw = twists(&lines);
    assert!(tw.first().is_some_and(|t| *t == [0.0; 3]), "{tw:?}");
    pico_tests::stop(&r, up);
}

#[test]
fn killing_drive_stops_the_robot_over_ros2_within_0_3_s() {
    let ns = NetNs::start();
    let listener = peer(&ns, "listen", 600);
    let (map, pm) = hospital_files();
    let pair = Pair::start(
        &ns,
        "hospital-2019-open.toml",
        "hospital-robot",
        &["--cabinets", "0", "1", "2"],
        &[
            "--map",
            &map,
            "--pointmap",
            &pm,
            "--cabinets",
            "0",
            "1",
            "2",
        ],
    );
    let mut lines = Vec::new();
    until_driving(&listener, &mut lines);
    let (_, status, _) = pico_tests::pico(&["status", "--instance", &pair.r]);
    let drive = pico_tests::worker_pid(&status, "drive").expect("drive runs");
    let t_kill = wall_s();
    // SAFETY: kill with a pid and a valid signal.
    unsafe { libc::kill(drive as i32, libc::SIGKILL) };
    pump(&listener, &mut lines, Duration::from_secs(1));
    let zero_after = lines
        .iter()
        .filter(|v| v["topic"] == "cmd_vel" && v["t"].as_f64().unwrap() > t_kill)
        .find(|v| {
            ["vx", "vy", "wz"]
                .iter()
                .all(|k| v[*k].as_f64() == Some(0.0))
        })
        .map(|v| v["t"].as_f64().unwrap() - t_kill);
    eprintln!("zero Twist {zero_after:?} s after drive died");
    assert!(
        zero_after.is_some_and(|s| s <= 0.3),
        "zero Twist {zero_after:?} s after drive died"
    );
    // The restarted drive drives PICO on.
    until_driving(&listener, &mut lines);
    let Pair {
        mut sim, robot, r, ..
    } = pair;
    sim.signal(libc::SIGINT);
    let _ = sim.wait(Duration::from_secs(30));
    pico_tests::stop(&r, robot);
}
