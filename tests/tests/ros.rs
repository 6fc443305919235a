//! The robot's side, through a real ROS 1 master: Debian's `roscore`, the
//! simulated PICO served on ROS by `pico-ros-robot` (its referee judges),
//! and the hospital set driving it through `pico-base-ros`; checked with
//! `rostopic`, which nobody here wrote. `scripts/system-deps --ros` (run by
//! `.ci/run`) installs them.
// Tests time their watchdogs by the wall clock.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::disallowed_methods)]

use pico_tests::{Proc, config, fresh_instance, pico, scenario_path, workspace};
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A `roscore` of the test's own, on a free port, in a process group that
/// is killed with it.
struct Roscore {
    child: Option<Child>,
    port: u16,
    home: tempfile::TempDir,
}

impl Roscore {
    fn start() -> Self {
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let mut core = Roscore {
            child: None,
            port,
            home: tempfile::tempdir().unwrap(),
        };
        core.restart();
        core
    }

    fn uri(&self) -> String {
        format!("http://127.0.0.1:{}", self.port)
    }

    fn env(&self) -> Vec<(&'static str, String)> {
        vec![
            ("ROS_MASTER_URI", self.uri()),
            ("ROS_HOME", self.home.path().display().to_string()),
        ]
    }

    /// A ROS tool with this master.
    fn tool(&self, tool: &str) -> Command {
        let mut c = Command::new(tool);
        c.envs(self.env());
        c
    }

    fn restart(&mut self) {
        let child = Command::new("roscore")
            .args(["-p", &self.port.to_string()])
            .envs(self.env())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .process_group(0)
            .spawn()
            .expect("roscore runs (scripts/system-deps --ros installs Debian's ROS 1)");
        self.child = Some(child);
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(30) {
            let ok = self
                .tool("rostopic")
                .arg("list")
                .output()
                .is_ok_and(|o| o.status.success());
            if ok {
                return;
            }
            std::thread::sleep(Duration::from_millis(200));
        }
        panic!("roscore did not come up on port {}", self.port);
    }

    fn stop(&mut self) {
        if let Some(mut c) = self.child.take() {
            // SAFETY: kill with a process group id and a valid signal.
            unsafe {
                libc::kill(-(c.id() as i32), libc::SIGINT);
            }
            let t0 = Instant::now();
            while t0.elapsed() < Duration::from_secs(5) {
                if let Ok(Some(_)) = c.try_wait() {
                    return;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            // SAFETY: as above.
            unsafe {
                libc::kill(-(c.id() as i32), libc::SIGKILL);
            }
            let _ = c.wait();
        }
    }
}

impl Drop for Roscore {
    fn drop(&mut self) {
        self.stop();
    }
}

fn env_refs<'a>(env: &'a [(&'static str, String)]) -> Vec<(&'static str, &'a str)> {
    env.iter().map(|(k, v)| (*k, v.as_str())).collect()
}

/// The simulated PICO served on ROS: `pico run SCENARIO --set ros-sim
/// --realtime` with its report in `report`.
fn world(core: &Roscore, scenario: &str, cabinets: &[&str], instance: &str, report: &Path) -> Proc {
    let (config, path) = (config(), scenario_path(scenario));
    let mut args = vec![
        "--config-dir",
        &config,
        "run",
        &path,
        "--set",
        "ros-sim",
        "--realtime",
        "--instance",
        instance,
        "--report",
        report.to_str().unwrap(),
        "--cabinets",
    ];
    args.extend_from_slice(cabinets);
    Proc::start_env("pico", &args, &env_refs(&core.env()))
}

/// `pico up hospital-robot` on the 2019 map, driving whatever robot the
/// master serves.
fn robot(core: &Roscore, cabinets: &[&str], instance: &str) -> Proc {
    let config = config();
    let uri = core.uri();
    let map = workspace().join("maps/hospital-2019.json");
    let pm = workspace().join("maps/hospital-2019.points.json");
    let (map, pm) = (map.display().to_string(), pm.display().to_string());
    let mut args = vec![
        "--config-dir",
        &config,
        "up",
        "hospital-robot",
        "--instance",
        instance,
        "--master",
        &uri,
        "--map",
        &map,
        "--pointmap",
        &pm,
        "--cabinets",
    ];
    args.extend_from_slice(cabinets);
    // No ROS_MASTER_URI here: `--master` is what reaches the bridge.
    Proc::start_env(
        "pico",
        &args,
        &[("ROS_HOME", core.home.path().to_str().unwrap())],
    )
}

/// The simulated PICO on ROS (`pico run --set ros-sim`) and the hospital
/// set driving it (`pico up hospital-robot`), both for `cabinets`.
struct Pair {
    // The processes go before their instances are cleaned up.
    sim: Proc,
    up: Proc,
    /// The robot set's instance.
    r: pico_tests::TestInstance,
    _w: pico_tests::TestInstance,
    dir: tempfile::TempDir,
}

impl Pair {
    fn start(core: &Roscore, scenario: &str, cabinets: &[&str]) -> Self {
        let (w, r) = (fresh_instance("rosw"), fresh_instance("rosr"));
        let dir = tempfile::tempdir().unwrap();
        let sim = world(
            core,
            scenario,
            cabinets,
            &w,
            &dir.path().join("report.json"),
        );
        let up = robot(core, cabinets, &r);
        Pair {
            sim,
            up,
            r,
            _w: w,
            dir,
        }
    }

    /// Waits for the run's end and returns its report.
    fn report(&mut self) -> serde_json::Value {
        let status = self
            .sim
            .wait(Duration::from_secs(300))
            .expect("the run ends");
        let path = self.dir.path().join("report.json");
        let rep: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        assert_eq!(rep["outcome"], "success", "{status:?}: {rep:#}");
        rep
    }

    /// Stops the robot set.
    fn stop(self) {
        pico_tests::stop(&self.r, self.up);
    }
}

/// `rostopic echo -p TOPIC` in the background: one CSV line per message,
/// its receipt time (ns since the epoch) first; stopped when dropped.
struct Echo(Child);

impl Drop for Echo {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn echo_csv(core: &Roscore, topic: &str, out: &Path) -> Echo {
    Echo(
        core.tool("rostopic")
            .args(["echo", "-p", topic])
            .stdout(std::fs::File::create(out).unwrap())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    )
}

/// The Twists in a `rostopic echo -p` file: (receipt ns, vx, vy, wz).
fn twists(file: &Path) -> Vec<(u64, f64, f64, f64)> {
    std::fs::read_to_string(file)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('%'))
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            Some((
                f.first()?.parse().ok()?,
                f.get(1)?.parse().ok()?,
                f.get(2)?.parse().ok()?,
                f.get(6)?.parse().ok()?,
            ))
        })
        .collect()
}

/// The wall clock, as ROS stamps it.
fn wall_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64
}

/// Waits until `file` holds a Twist that moves PICO.
fn wait_for_driving(file: &Path) {
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(60) {
        if twists(file).iter().any(|t| t.1.abs() > 0.05) {
            return;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    panic!("PICO never drove");
}

fn status(instance: &str) -> String {
    pico(&["status", "--instance", instance]).1
}

/// Waits until the robot set's bridge runs as a process other than `old`
/// and says it is running; returns its pid.
fn bridge_back(instance: &str, old: Option<u32>) -> u32 {
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(30) {
        let s = status(instance);
        let pid = pico_tests::worker_pid(&s, "base");
        let running = s
            .lines()
            .any(|l| l.starts_with("base") && l.contains("running"));
        if let Some(pid) = pid.filter(|&p| running && Some(p) != old) {
            return pid;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    panic!("the bridge did not come back: {}", status(instance));
}

/// How far the robot set's pose is from the simulator's truth, m.
fn pose_error(robot: &str, sim: &str) -> f64 {
    let pose = pico_tests::tap_sample(robot, "world/pose");
    let truth = pico_tests::tap_sample(sim, "sim/truth");
    let d = |k: &str| pose[k].as_f64().unwrap() - truth[k].as_f64().unwrap();
    d("x_m").hypot(d("y_m"))
}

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
    let drive = pico_tests::worker_pid(&status(&r), "drive").expect("drive runs");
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
    .map(|w| pico_tests::worker_pid(&s, w).expect(w))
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
    let base = pico_tests::worker_pid(&status(&r), "base").expect("the bridge runs");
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
    assert!(
        s.lines()
            .any(|l| l.starts_with("base") && l.contains("degraded")),
        "{s}"
    );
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
    assert!(
        s.lines()
            .any(|l| l.starts_with("base") && l.contains("running")),
        "{s}"
    );
    assert_eq!(
        pico_tests::worker_pid(&s, "base"),
        Some(base),
        "the bridge lived through it"
    );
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
    let pid = |s: &str, w: &str| pico_tests::worker_pid(s, w).expect(w);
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

/// Waits until the robot set's `base` line in `pico status` says `state`.
fn base_says(instance: &str, state: &str, within: Duration) -> bool {
    let t0 = Instant::now();
    while t0.elapsed() < within {
        let s = status(instance);
        if s.lines()
            .any(|l| l.starts_with("base") && l.contains(state))
        {
            return true;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    false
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

/// `pico tap echo SERVICE --json` of `instance` into `out` until dropped.
fn tap_into(instance: &str, service: &str, out: &Path) -> Echo {
    Echo(
        Command::new(pico_tests::bin("pico"))
            .args(["tap", "echo", service, "--json", "--instance", instance])
            .stdout(std::fs::File::create(out).unwrap())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    )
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
