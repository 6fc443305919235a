//! What the ROS 2 tests share, over DDS and over rmw_zenoh: an independent
//! peer (Cyclone DDS's or Eclipse Zenoh's Python API, `tests/py`), the
//! simulated PICO served on ROS 2 with a robot set driving it, and readers
//! of what the peer heard. Everything runs inside a [`NetNs`].

use crate::{NetNs, Proc, config, fresh_instance, scenario_path, test_python, workspace};
use std::time::{Duration, Instant};

/// One ROS 2 middleware: its peer script, the set that serves the simulated
/// PICO on it and the robot profile that drives it.
#[derive(Debug, Clone, Copy)]
pub struct Middleware {
    /// `tests/py/<peer>`.
    pub peer: &'static str,
    /// The set of `pico run --set`.
    pub sim_set: &'static str,
    /// The profile of `pico up --robot`.
    pub robot: &'static str,
}

/// ROS 2 over DDS, checked with Cyclone DDS.
pub const DDS: Middleware = Middleware {
    peer: "dds_peer.py",
    sim_set: "ros2-sim",
    robot: "pico-ros2",
};

/// ROS 2 over rmw_zenoh, checked with Eclipse Zenoh (the peer is the router).
pub const ZENOH: Middleware = Middleware {
    peer: "zenoh_peer.py",
    sim_set: "ros2-zenoh-sim",
    robot: "pico-ros2-zenoh",
};

impl Middleware {
    /// The peer in `mode` for `seconds`, inside `ns`, once it is ready;
    /// its `ready` line.
    pub fn peer(&self, ns: &NetNs, mode: &str, seconds: u32) -> (Proc, serde_json::Value) {
        // Built first: the peer's time runs from here.
        crate::bin("pico");
        let mut c = ns.command(test_python());
        c.arg(workspace().join("tests/py").join(self.peer))
            .args([mode, &seconds.to_string()]);
        let p = Proc::spawn(c);
        let ready = p
            .line(Duration::from_secs(60))
            .expect("the ROS 2 peer starts");
        let v: serde_json::Value = serde_json::from_str(&ready).unwrap_or_default();
        assert_eq!(v["ready"], true, "{ready}");
        (p, v)
    }
}

/// Every JSON line the peer printed until `quiet` passes without one.
pub fn heard(p: &Proc, quiet: Duration) -> Vec<serde_json::Value> {
    std::iter::from_fn(|| p.line(quiet))
        .filter_map(|l| serde_json::from_str(&l).ok())
        .collect()
}

/// The Twists among `lines`: (vx, vy, wz).
pub fn twists(lines: &[serde_json::Value]) -> Vec<[f64; 3]> {
    lines
        .iter()
        .filter(|v| v["topic"] == "cmd_vel")
        .map(|v| ["vx", "vy", "wz"].map(|k| v[k].as_f64().unwrap_or(f64::NAN)))
        .collect()
}

/// `pico ARGS` inside `ns`.
pub fn pico_in(ns: &NetNs, args: &[&str]) -> Proc {
    let mut c = ns.bin("pico");
    c.args(["--config-dir", &config()]).args(args);
    Proc::spawn(c)
}

/// The simulated PICO on ROS 2 (`pico run SCENARIO --set <sim set>`) and a
/// robot set driving it (`pico up SET --robot <profile>`), inside a
/// namespace.
pub struct Pair {
    /// The simulated PICO's run.
    pub sim: Proc,
    /// The robot set.
    pub robot: Proc,
    /// The robot set's instance.
    pub r: crate::TestInstance,
    /// The simulated PICO's instance.
    pub w: crate::TestInstance,
    dir: tempfile::TempDir,
}

impl Pair {
    /// Starts both, with extra arguments for each.
    pub fn start(
        mw: Middleware,
        ns: &NetNs,
        scenario: &str,
        set: &str,
        run_extra: &[&str],
        up_extra: &[&str],
    ) -> Pair {
        let (w, r) = (fresh_instance("r2w"), fresh_instance("r2r"));
        let dir = tempfile::tempdir().expect("a temporary directory");
        let report = dir.path().join("report.json");
        let path = scenario_path(scenario);
        let report = report.to_str().expect("a UTF-8 path");
        let mut run = vec![
            "run",
            &path,
            "--set",
            mw.sim_set,
            "--realtime",
            "--instance",
            &w,
            "--report",
            report,
        ];
        let mut up = vec!["up", set, "--robot", mw.robot, "--instance", &r];
        run.extend_from_slice(run_extra);
        up.extend_from_slice(up_extra);
        let sim = pico_in(ns, &run);
        let robot = pico_in(ns, &up);
        Pair {
            sim,
            robot,
            r,
            w,
            dir,
        }
    }

    /// Waits for the run's end, stops the robot set and returns the report.
    pub fn report(mut self) -> serde_json::Value {
        let status = self
            .sim
            .wait(Duration::from_secs(300))
            .expect("the run ends");
        crate::stop(&self.r, self.robot);
        let path = self.dir.path().join("report.json");
        serde_json::from_str(
            &std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{status:?}: {e}")),
        )
        .expect("a JSON report")
    }

    /// Interrupts the run and stops the robot set.
    pub fn stop(self) {
        let Pair {
            mut sim, robot, r, ..
        } = self;
        sim.signal(libc::SIGINT);
        let _ = sim.wait(Duration::from_secs(30));
        crate::stop(&r, robot);
    }
}

/// The 2019 map and point map, for `pico up hospital-robot`.
pub fn hospital_files() -> (String, String) {
    let f = |p: &str| workspace().join(p).display().to_string();
    (
        f("maps/hospital-2019.json"),
        f("maps/hospital-2019.points.json"),
    )
}

/// `pico up hospital-robot`'s arguments for `cabinets`.
pub fn hospital_up(cabinets: &[&'static str]) -> Vec<String> {
    let (map, pm) = hospital_files();
    let mut v = vec!["--map".to_owned(), map, "--pointmap".to_owned(), pm];
    v.push("--cabinets".to_owned());
    v.extend(cabinets.iter().map(|c| (*c).to_owned()));
    v
}

/// The wall clock in seconds, as the peers stamp what they hear.
pub fn wall_s() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// Reads the peer's lines for `d`, adding them to `into`.
pub fn pump(p: &Proc, into: &mut Vec<serde_json::Value>, d: Duration) {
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
pub fn until_driving(p: &Proc, into: &mut Vec<serde_json::Value>) {
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(90) {
        pump(p, into, Duration::from_millis(100));
        if into
            .iter()
            .rev()
            .take(5)
            .any(|v| v["topic"] == "cmd_vel" && v["vx"].as_f64().is_some_and(|x| x.abs() > 0.05))
        {
            return;
        }
    }
    panic!("PICO never drove");
}

/// A success without a bump.
pub fn assert_clean_success(rep: &serde_json::Value) {
    assert_eq!(rep["outcome"], "success", "{rep:#}");
    assert_eq!(rep["bumps"], 0, "{rep:#}");
}

/// Whether the `base` line of `pico status` says `state` within `within`.
pub fn base_says(instance: &str, state: &str, within: Duration) -> bool {
    let t0 = Instant::now();
    while t0.elapsed() < within {
        let (_, out, _) = crate::pico(&["status", "--json", "--instance", instance]);
        if serde_json::from_str(&out).is_ok_and(|v| crate::Status(v).state("base") == Some(state)) {
            return true;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    false
}

/// The Twists the robot set sends are within PICO's caps, it drove, its
/// last word is zero, and while driving it sent 25–35 a second; the rate.
pub fn assert_twists_while_driving(lines: &[serde_json::Value]) -> f64 {
    let tw = twists(lines);
    assert!(tw.len() > 100, "{} twists", tw.len());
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
    let t = |v: &serde_json::Value| v["t"].as_f64().unwrap_or(f64::NAN);
    let times: Vec<f64> = lines
        .iter()
        .filter(|v| v["topic"] == "cmd_vel" && v["vx"].as_f64().is_some_and(|x| x.abs() > 0.05))
        .map(t)
        .collect();
    let (first, last) = (times[0], times[times.len() - 1]);
    let all_between = lines
        .iter()
        .filter(|v| v["topic"] == "cmd_vel" && (first..=last).contains(&t(v)))
        .count();
    let hz = (all_between - 1) as f64 / (last - first);
    assert!((25.0..=35.0).contains(&hz), "Twists at {hz:.1} Hz");
    hz
}

/// Kills the robot set's drive while PICO drives: the seconds until the
/// peer hears a zero Twist; then waits for the restarted drive to drive.
pub fn zero_after_killing_drive(pair: &Pair, listener: &Proc) -> Option<f64> {
    let mut lines = Vec::new();
    until_driving(listener, &mut lines);
    let drive = crate::status(&pair.r).pid("drive").expect("drive runs");
    let t_kill = wall_s();
    // SAFETY: kill with a pid and a valid signal.
    unsafe { libc::kill(drive as i32, libc::SIGKILL) };
    pump(listener, &mut lines, Duration::from_secs(1));
    let zero_after = lines
        .iter()
        .filter(|v| v["topic"] == "cmd_vel" && v["t"].as_f64().is_some_and(|t| t > t_kill))
        .find(|v| {
            ["vx", "vy", "wz"]
                .iter()
                .all(|k| v[*k].as_f64() == Some(0.0))
        })
        .and_then(|v| v["t"].as_f64())
        .map(|t| t - t_kill);
    // The restarted drive drives PICO on.
    until_driving(listener, &mut lines);
    zero_after
}

/// A robot peer publishing a 1081-beam best-effort laser: the scans reach
/// perception decimated, nothing drives, and its leaving and return are
/// noticed (degraded, then running with a zero Twist first).
pub fn a_robot_leaves_and_returns(mw: Middleware) {
    let ns = NetNs::start();
    // The robot leaves after 15 s.
    let (mut robot, _) = mw.peer(&ns, "robot", 15);
    let r = fresh_instance("r2p");
    let up = pico_in(
        &ns,
        &[
            "up",
            "perceive-robot",
            "--robot",
            mw.robot,
            "--instance",
            &r,
        ],
    );
    let t0 = Instant::now();
    while crate::pico(&["status", "--instance", &r]).0 != Some(0)
        && t0.elapsed() < Duration::from_secs(30)
    {
        std::thread::sleep(Duration::from_millis(100));
    }
    // 1081 beams over ±2.35 rad: decimated by two into the contract.
    // Every scan (a decoy of another type would differ).
    for _ in 0..5 {
        let raw = crate::tap_sample(&r, "sensors/scan");
        assert_eq!(raw["beams"], 541, "{raw}");
    }
    let seen = crate::tap_sample(&r, "perception/scan");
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
    let (back, _) = mw.peer(&ns, "robot", 60);
    assert!(
        base_says(&r, "running", Duration::from_secs(20)),
        "the bridge never noticed the robot come back"
    );
    let mut lines = Vec::new();
    pump(&back, &mut lines, Duration::from_secs(1));
    let tw = twists(&lines);
    assert!(tw.first().is_some_and(|t| *t == [0.0; 3]), "{tw:?}");
    crate::stop(&r, up);
}

/// Stops the simulated robot's ROS node (SIGTERM to the `ros` worker, which
/// its supervisor restarts at once) while PICO drives: the bridge finds the
/// robot gone and sends zero, finds it back and holds it at zero for the
/// profile's `resume-after-ms` (1 s), and then drives again. What the peer
/// hears after the kill: a zero within 1 s, and the first Twist that
/// moves PICO again at least 0.9 s after it; the seconds from the kill to
/// that Twist.
pub fn robot_gone_and_back(pair: &Pair, listener: &Proc) -> f64 {
    let mut lines = Vec::new();
    until_driving(listener, &mut lines);
    let ros = crate::status(&pair.w)
        .pid("ros")
        .expect("the robot's node runs");
    let t_kill = wall_s();
    // SAFETY: kill with a pid and a valid signal.
    unsafe { libc::kill(ros as i32, libc::SIGTERM) };
    let mut after = Vec::new();
    pump(listener, &mut after, Duration::from_millis(500));
    until_driving(listener, &mut after);
    let t = |v: &serde_json::Value| v["t"].as_f64().unwrap_or(f64::NAN);
    let moving = |v: &serde_json::Value| {
        ["vx", "vy", "wz"]
            .iter()
            .any(|k| v[*k].as_f64().is_some_and(|x| x != 0.0))
    };
    let since: Vec<&serde_json::Value> = lines
        .iter()
        .chain(&after)
        .filter(|v| v["topic"] == "cmd_vel" && t(v) > t_kill)
        .collect();
    // Gone: a zero within a second (the bridge looks every 0.1 s, and the
    // node takes a moment to close its session).
    let first_zero = since
        .iter()
        .position(|v| !moving(v))
        .expect("a zero Twist after the robot left");
    let zero_at = t(since[first_zero]) - t_kill;
    assert!(zero_at <= 1.0, "the first zero {zero_at:.2} s after");
    // Back, and held: zeros for the hold, then PICO drives.
    let first_move = since[first_zero..]
        .iter()
        .find(|v| moving(v))
        .map(|v| t(v) - t_kill)
        .expect("PICO drives again");
    assert!(
        first_move - zero_at >= 0.9,
        "PICO moved {:.2} s after the first zero: no hold",
        first_move - zero_at
    );
    first_move
}

/// Over `mw`, while a robot set drives the simulated PICO through the open
/// hospital: drive SIGKILLed gives a zero Twist within 0.3 s, and the
/// simulated robot's ROS node restarted gives zero, the hold, and driving
/// again ([`robot_gone_and_back`]). Prints both figures.
#[allow(clippy::print_stderr)] // the figures, for `--no-capture`
pub fn drive_killed_then_the_robot_node(mw: Middleware) {
    let ns = NetNs::start();
    let (listener, _) = mw.peer(&ns, "listen", 600);
    let up = hospital_up(&["0", "1", "2"]);
    let up: Vec<&str> = up.iter().map(String::as_str).collect();
    let pair = Pair::start(
        mw,
        &ns,
        "hospital-2019-open.toml",
        "hospital-robot",
        &["--cabinets", "0", "1", "2"],
        &up,
    );
    let zero_after = zero_after_killing_drive(&pair, &listener);
    eprintln!("zero Twist {zero_after:?} s after drive died");
    assert!(
        zero_after.is_some_and(|s| s <= 0.3),
        "zero Twist {zero_after:?} s after drive died"
    );
    let back = robot_gone_and_back(&pair, &listener);
    eprintln!("the robot's node killed: PICO moved again {back:.2} s later, zeros before");
    pair.stop();
}

/// The open hospital (cabinet 0) through `mw`, with the peer listening:
/// the run is a clean success and the Twists are as
/// [`assert_twists_while_driving`] wants. Everything the peer heard, and
/// its `ready` line.
#[allow(clippy::print_stderr)] // the rate, for `--no-capture`
pub fn open_hospital_heard(mw: Middleware) -> (Vec<serde_json::Value>, serde_json::Value) {
    let ns = NetNs::start();
    let (listener, ready) = mw.peer(&ns, "listen", 600);
    let up = hospital_up(&["0"]);
    let up: Vec<&str> = up.iter().map(String::as_str).collect();
    let rep = Pair::start(
        mw,
        &ns,
        "hospital-2019-open.toml",
        "hospital-robot",
        &["--cabinets", "0"],
        &up,
    )
    .report();
    assert_clean_success(&rep);
    std::thread::sleep(Duration::from_millis(500));
    listener.signal(libc::SIGINT);
    let lines = heard(&listener, Duration::from_secs(10));
    let hz = assert_twists_while_driving(&lines);
    eprintln!("Twists at {hz:.1} Hz while driving");
    (lines, ready)
}
