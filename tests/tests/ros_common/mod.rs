//! What the ROS 1 tests share: a `roscore` of the test's own, the simulated
//! PICO served on it and the robot set driving it, `rostopic echo` and tap
//! readers of what went by.
// Each test file uses what it needs of this.
#![allow(
    dead_code,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::disallowed_methods
)]

use pico_tests::{Proc, config, fresh_instance, scenario_path, workspace};
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A `roscore` of the test's own, on a free port, in a process group that
/// is killed with it.
pub struct Roscore {
    pub child: Option<Child>,
    pub port: u16,
    pub home: tempfile::TempDir,
}

impl Roscore {
    pub fn start() -> Self {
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

    pub fn uri(&self) -> String {
        format!("http://127.0.0.1:{}", self.port)
    }

    pub fn env(&self) -> Vec<(&'static str, String)> {
        vec![
            ("ROS_MASTER_URI", self.uri()),
            ("ROS_HOME", self.home.path().display().to_string()),
        ]
    }

    /// A ROS tool with this master.
    pub fn tool(&self, tool: &str) -> Command {
        let mut c = Command::new(tool);
        c.envs(self.env());
        c
    }

    pub fn restart(&mut self) {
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

    pub fn stop(&mut self) {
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

pub fn env_refs<'a>(env: &'a [(&'static str, String)]) -> Vec<(&'static str, &'a str)> {
    env.iter().map(|(k, v)| (*k, v.as_str())).collect()
}

/// The simulated PICO served on ROS: `pico run SCENARIO --set ros-sim
/// --realtime` with its report in `report`.
pub fn world(
    core: &Roscore,
    scenario: &str,
    cabinets: &[&str],
    instance: &str,
    report: &Path,
) -> Proc {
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
pub fn robot(core: &Roscore, cabinets: &[&str], instance: &str) -> Proc {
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
pub struct Pair {
    // The processes go before their instances are cleaned up.
    pub sim: Proc,
    pub up: Proc,
    /// The robot set's instance.
    pub r: pico_tests::TestInstance,
    pub _w: pico_tests::TestInstance,
    pub dir: tempfile::TempDir,
}

impl Pair {
    pub fn start(core: &Roscore, scenario: &str, cabinets: &[&str]) -> Self {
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
    pub fn report(&mut self) -> serde_json::Value {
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
    pub fn stop(self) {
        pico_tests::stop(&self.r, self.up);
    }
}

/// `rostopic echo -p TOPIC` in the background: one CSV line per message,
/// its receipt time (ns since the epoch) first; stopped when dropped.
pub struct Echo(Child);

impl Drop for Echo {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

pub fn echo_csv(core: &Roscore, topic: &str, out: &Path) -> Echo {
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
pub fn twists(file: &Path) -> Vec<(u64, f64, f64, f64)> {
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
pub fn wall_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64
}

/// Waits until `file` holds a Twist that moves PICO.
pub fn wait_for_driving(file: &Path) {
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(60) {
        if twists(file).iter().any(|t| t.1.abs() > 0.05) {
            return;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    panic!("PICO never drove");
}
pub use pico_tests::status;

/// Waits until the robot set's bridge runs as a process other than `old`
/// and says it is running; returns its pid.
pub fn bridge_back(instance: &str, old: Option<u32>) -> u32 {
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(30) {
        let s = status(instance);
        let pid = s.pid("base");
        let running = s.state("base") == Some("running");
        if let Some(pid) = pid.filter(|&p| running && Some(p) != old) {
            return pid;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    panic!("the bridge did not come back: {}", status(instance));
}

/// How far the robot set's pose is from the simulator's truth, m.
pub fn pose_error(robot: &str, sim: &str) -> f64 {
    let pose = pico_tests::tap_sample(robot, "world/pose");
    let truth = pico_tests::tap_sample(sim, "sim/truth");
    let d = |k: &str| pose[k].as_f64().unwrap() - truth[k].as_f64().unwrap();
    d("x_m").hypot(d("y_m"))
}

/// `pico tap echo SERVICE --json` of `instance` into `out` until dropped.
pub fn tap_into(instance: &str, service: &str, out: &Path) -> Echo {
    Echo(
        Command::new(pico_tests::bin("pico"))
            .args(["tap", "echo", service, "--json", "--instance", instance])
            .stdout(std::fs::File::create(out).unwrap())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    )
}
