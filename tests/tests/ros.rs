//! The robot's side, through a real ROS 1 master: Debian's `roscore`, the
//! simulated PICO served on ROS by `pico-ros-robot` (its referee judges),
//! and the hospital set driving it through `pico-base-ros`; checked with
//! `rostopic`, which nobody here wrote. `scripts/system-deps --ros` (run by
//! `.ci/run`) installs them.
// Tests time their watchdogs by the wall clock.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::disallowed_methods)]

mod ros_common;

use ros_common::*;
use std::time::{Duration, Instant};

#[test]
fn the_open_hospital_through_a_real_ros_master_and_rostopic_sees_the_twists() {
    let core = Roscore::start();
    let mut pair = Pair::start(&core, "hospital-2019-open.toml", &["0"]);
    // While the set runs: rostopic's rate and one message.
    let csv = pair.dir.path().join("cmd.csv");
    let echo = echo_csv(&core, "/pico/cmd_vel", &csv);
    wait_for_driving(&csv);
    let hz = core
        .tool("timeout")
        .args(["6", "rostopic", "hz", "/pico/cmd_vel"])
        .envs(core.env())
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&hz.stdout);
    let rate: f64 = text
        .lines()
        .filter_map(|l| l.trim().strip_prefix("average rate: "))
        .next_back()
        .unwrap_or_else(|| panic!("rostopic hz printed no rate: {text}"))
        .parse()
        .unwrap();
    assert!((25.0..=35.0).contains(&rate), "rostopic hz: {rate} Hz");
    let one = core
        .tool("rostopic")
        .args(["echo", "-n", "1", "/pico/cmd_vel"])
        .output()
        .unwrap();
    let yaml = String::from_utf8_lossy(&one.stdout);
    let values: Vec<f64> = yaml
        .lines()
        .filter_map(|l| l.trim().split_once(": ").and_then(|(_, v)| v.parse().ok()))
        .collect();
    assert_eq!(values.len(), 6, "a Twist: {yaml}");
    assert!(values[0].abs() <= 0.5 && values[1].abs() <= 0.5, "{yaml}");
    assert!(values[5].abs() <= 1.2, "{yaml}");
    let rep = pair.report();
    assert_eq!(rep["bumps"], 0);
    drop(echo);
    // Every Twist the robot got was within the caps.
    assert!(
        twists(&csv)
            .iter()
            .all(|t| t.1.abs() <= 0.5 && t.2.abs() <= 0.5 && t.3.abs() <= 1.2)
    );
    pair.stop();
}

#[test]
fn the_finals_closed_door_through_ros() {
    let core = Roscore::start();
    // Cabinet 1 lies in room 1, whose door to room 0 is closed.
    let mut pair = Pair::start(&core, "hospital-2019-final.toml", &["1"]);
    let rep = pair.report();
    assert_eq!(rep["bumps"], 0);
    // PICO met the closed door and said so (through /pico/speak).
    let said = rep["mission_log"].to_string();
    assert!(said.contains("the door on path 14-15 is closed"), "{said}");
    pair.stop();
}

#[test]
fn killing_drive_or_the_supervisor_stops_the_robot() {
    let core = Roscore::start();
    let mut pair = Pair::start(&core, "hospital-2019-open.toml", &["0", "1", "2"]);
    let r = pair.r.name().to_owned();
    let csv = pair.dir.path().join("cmd.csv");
    let _echo = echo_csv(&core, "/pico/cmd_vel", &csv);
    wait_for_driving(&csv);
    let stopped_within = |t_kill: u64, bound_ms: u64| {
        std::thread::sleep(Duration::from_millis(bound_ms + 500));
        twists(&csv)
            .iter()
            .filter(|t| t.0 > t_kill && t.1 == 0.0 && t.2 == 0.0 && t.3 == 0.0)
            .map(|t| (t.0 - t_kill) / 1_000_000)
            .next()
    };
    // SIGKILL drive: zero velocity within 0.3 s (the supervisor restarts it).
    let drive = status(&r).pid("drive").expect("drive runs");
    let t_kill = wall_ns();
    // SAFETY: kill with a pid and a valid signal.
    unsafe { libc::kill(drive as i32, libc::SIGKILL) };
    let ms = stopped_within(t_kill, 300);
    assert!(
        ms.is_some_and(|ms| ms <= 300),
        "zero Twist {ms:?} ms after drive died"
    );
    // SIGKILL the supervisor: zero velocity, and every worker gone, within 3 s.
    wait_for_driving(&csv);
    let s = status(&r);
    let pids: Vec<u32> = [
        "base",
        "perception",
        "detection",
        "localiser",
        "planner",
        "mission",
        "drive",
    ]
    .iter()
    .map(|w| s.pid(w).expect(w))
    .collect();
    let driving_again = twists(&csv).last().unwrap().0;
    let t_kill = wall_ns().max(driving_again);
    pair.up.signal(libc::SIGKILL);
    let _ = pair.up.wait(Duration::from_secs(1));
    let ms = stopped_within(t_kill, 3000);
    assert!(
        ms.is_some_and(|ms| ms <= 3000),
        "zero Twist {ms:?} ms after the supervisor died"
    );
    let t0 = Instant::now();
    while pids.iter().any(|&p| pico_tests::alive(p)) && t0.elapsed() < Duration::from_secs(3) {
        std::thread::sleep(Duration::from_millis(20));
    }
    let orphans: Vec<u32> = pids.into_iter().filter(|&p| pico_tests::alive(p)).collect();
    assert!(
        orphans.is_empty(),
        "workers left 3 s after the supervisor died: {orphans:?}"
    );
}

#[test]
fn a_master_that_goes_away_holds_the_robot_and_its_return_starts_with_zero() {
    let mut core = Roscore::start();
    let pair = Pair::start(&core, "hospital-2019-open.toml", &["0", "1", "2"]);
    let r = pair.r.name().to_owned();
    let csv = pair.dir.path().join("cmd.csv");
    let echo = echo_csv(&core, "/pico/cmd_vel", &csv);
    wait_for_driving(&csv);
    let base = status(&r).pid("base").expect("the bridge runs");
    let t_stop = wall_ns();
    core.stop();
    // On the connection still open: zero velocity.
    std::thread::sleep(Duration::from_secs(2));
    drop(echo);
    assert!(
        twists(&csv)
            .iter()
            .any(|t| t.0 > t_stop && t.1 == 0.0 && t.3 == 0.0),
        "no zero Twist once the master was gone"
    );
    // The set says so.
    let s = status(&r);
    assert!(s.state("base") == Some("degraded"), "{s}");
    core.restart();
    let csv2 = pair.dir.path().join("cmd2.csv");
    let echo = echo_csv(&core, "/pico/cmd_vel", &csv2);
    let t0 = Instant::now();
    while twists(&csv2).is_empty() && t0.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(50));
    }
    wait_for_driving(&csv2);
    let after = twists(&csv2);
    assert!(
        after[0].1 == 0.0 && after[0].3 == 0.0,
        "the first Twist after the master came back: {:?}",
        after[0]
    );
    let s = status(&r);
    assert!(s.state("base") == Some("running"), "{s}");
    assert_eq!(s.pid("base"), Some(base), "the bridge lived through it");
    drop(echo);
    pair.stop();
}

#[test]
fn a_killed_bridge_or_a_master_restart_keeps_pico_s_place_and_the_mission_carries_on() {
    let mut core = Roscore::start();
    let mut pair = Pair::start(&core, "hospital-2019-open.toml", &["0", "1"]);
    let (r, w) = (pair.r.name().to_owned(), pair._w.name().to_owned());
    pair.sim
        .line_where(Duration::from_secs(120), |l| {
            l.contains("cabinet 0 visited")
        })
        .expect("PICO reaches cabinet 0");
    let s = status(&r);
    let pid = |s: &pico_tests::Status, w: &str| s.pid(w).expect(w);
    let (base, localiser, mission) = (pid(&s, "base"), pid(&s, "localiser"), pid(&s, "mission"));
    // SAFETY: kill with a pid and a valid signal.
    unsafe { libc::kill(base as i32, libc::SIGKILL) };
    let base = bridge_back(&r, Some(base));
    let e = pose_error(&r, &w);
    assert!(
        e < 0.1,
        "after the bridge's restart PICO is placed {e:.3} m off"
    );
    // The master goes away and comes back.
    core.stop();
    std::thread::sleep(Duration::from_secs(2));
    core.restart();
    bridge_back(&r, None);
    let e = pose_error(&r, &w);
    assert!(
        e < 0.1,
        "after the master's restart PICO is placed {e:.3} m off"
    );
    let s = status(&r);
    assert_eq!(
        pid(&s, "base"),
        base,
        "the bridge lived through the master's restart"
    );
    assert_eq!(
        (pid(&s, "localiser"), pid(&s, "mission")),
        (localiser, mission),
        "the rest of the robot set kept running"
    );
    let rep = pair.report();
    assert_eq!(rep["bumps"], 0);
    assert_eq!(
        rep["cabinets_visited"],
        serde_json::json!([0, 1]),
        "{rep:#}"
    );
    let said = rep["mission_log"].to_string();
    assert_eq!(
        said.matches("I am PICO").count(),
        1,
        "the mission started over: {said}"
    );
    pair.stop();
}
