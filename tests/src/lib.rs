//! Helpers for the end-to-end tests: build the binaries once, start real
//! processes in fresh instances, read their output with a watchdog.
// Test support: a failed expectation here is a failed test, so panicking is right.
#![allow(clippy::expect_used, clippy::unwrap_used, clippy::panic)]
// The set helpers bound their waits by wall time.
#![allow(clippy::disallowed_methods)]

pub mod ros2;

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::Once;
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

/// A scratch folder for one test, removed when it is dropped; it derefs to
/// its path.
pub struct Scratch(tempfile::TempDir);

impl std::ops::Deref for Scratch {
    type Target = std::path::Path;
    fn deref(&self) -> &std::path::Path {
        self.0.path()
    }
}

/// A new [`Scratch`] folder.
pub fn scratch() -> Scratch {
    Scratch(tempfile::tempdir().expect("a temporary folder"))
}

/// A path as a command-line argument (the tests' paths are UTF-8).
pub fn arg(p: &std::path::Path) -> &str {
    p.to_str().expect("a UTF-8 path")
}

/// The workspace root.
pub fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(PathBuf::from)
        .unwrap_or_default()
}

/// Where cargo puts the debug binaries.
pub fn bin_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace().join("target"))
        .join("debug")
}

/// Builds every binary of the workspace once per test process (a no-op when
/// they are up to date), then returns the path of `name`.
pub fn bin(name: &str) -> PathBuf {
    static BUILD: Once = Once::new();
    BUILD.call_once(|| {
        let status = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
            .args(["build", "--workspace", "--bins"])
            .args(if cfg!(feature = "zenoh") {
                &["--features", "pico-base-ros/zenoh"][..]
            } else {
                &[]
            })
            .current_dir(workspace())
            .status();
        assert!(
            status.is_ok_and(|s| s.success()),
            "building the binaries failed"
        );
    });
    bin_dir().join(name)
}

/// A fresh instance whose leftovers are removed when the guard drops (after
/// the test's processes, which are declared later and so dropped first).
pub struct TestInstance {
    name: String,
}

impl TestInstance {
    /// The instance name.
    pub fn name(&self) -> &str {
        &self.name
    }
}

impl std::ops::Deref for TestInstance {
    type Target = str;
    fn deref(&self) -> &str {
        &self.name
    }
}

impl Drop for TestInstance {
    fn drop(&mut self) {
        if let Ok(instance) = pico_harness::Instance::new(&self.name) {
            let _ = instance.remove_leftovers();
        }
    }
}

/// A fresh instance, unique per test process and call.
pub fn fresh_instance(tag: &str) -> TestInstance {
    static N: AtomicU32 = AtomicU32::new(0);
    TestInstance {
        name: format!(
            "t{}-{}-{}",
            std::process::id(),
            tag,
            N.fetch_add(1, Ordering::Relaxed)
        ),
    }
}

/// A test that cannot run here (it needs root, or a tool): outside CI it
/// says so and the caller returns; under CI (`CI` set), where every test
/// must run, it fails instead of passing without testing.
#[allow(clippy::print_stderr)] // the notice is for the person running the tests
pub fn cannot_run_here(why: &str) {
    assert!(
        std::env::var_os("CI").is_none(),
        "this test must run under CI, and cannot: {why}"
    );
    eprintln!("skipped: {why}");
}

/// A private network namespace that has only `lo` (up, with multicast on and
/// a multicast route, as DDS discovery wants), held open by a `sleep` in
/// it: what runs inside reaches nothing beyond this machine. Needs root
/// (CI runs as root).
pub struct NetNs {
    holder: Child,
}

impl NetNs {
    /// Makes the namespace.
    pub fn start() -> NetNs {
        let mut holder = Command::new("unshare")
            .args([
                "-n",
                "sh",
                "-c",
                "ip link set lo up && ip link set lo multicast on && \
                 ip route add 224.0.0.0/4 dev lo && echo ready && exec sleep 100000",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("unshare runs (util-linux)");
        let mut ready = String::new();
        let _ = BufReader::new(holder.stdout.take().expect("piped stdout")).read_line(&mut ready);
        assert_eq!(
            ready.trim(),
            "ready",
            "cannot make a private network namespace (unshare -n needs root)"
        );
        NetNs { holder }
    }

    /// `program` to run inside the namespace.
    pub fn command(&self, program: impl AsRef<std::ffi::OsStr>) -> Command {
        let mut c = Command::new("nsenter");
        c.args(["-t", &self.holder.id().to_string(), "-n", "--"])
            .arg(program);
        c
    }

    /// The pico binary `bin` to run inside the namespace.
    pub fn bin(&self, bin: &str) -> Command {
        self.command(self::bin(bin))
    }
}

impl Drop for NetNs {
    fn drop(&mut self) {
        let _ = self.holder.kill();
        let _ = self.holder.wait();
    }
}

/// A started process whose stdout lines arrive on a channel.
pub struct Proc {
    /// The child.
    pub child: Child,
    lines: Receiver<String>,
}

impl Proc {
    /// Starts `bin` with `args` in `instance`; stdout is captured line by line,
    /// stderr is inherited (shown when a test fails).
    pub fn start(bin: &str, instance: &str, args: &[&str]) -> Proc {
        let mut all = vec!["--instance", instance];
        all.extend_from_slice(args);
        Self::start_raw(bin, &all)
    }

    /// Starts `bin` with exactly `args`.
    pub fn start_raw(bin: &str, args: &[&str]) -> Proc {
        Self::start_env(bin, args, &[])
    }

    /// Starts `bin` with exactly `args` and the environment variables `env`
    /// added.
    pub fn start_env(bin: &str, args: &[&str], env: &[(&str, &str)]) -> Proc {
        let mut c = Command::new(self::bin(bin));
        c.args(args).envs(env.iter().copied());
        Self::spawn(c)
    }

    /// Starts `command` (logging at `warn` unless it says otherwise), its
    /// stdout captured line by line, its stderr inherited.
    pub fn spawn(mut command: Command) -> Proc {
        if command.get_envs().all(|(k, _)| k != "PICO_LOG") {
            command.env("PICO_LOG", "warn");
        }
        let mut child = command
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {:?}: {e}", command.get_program()));
        let (tx, rx) = channel();
        let stdout = child.stdout.take().expect("piped stdout");
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Proc { child, lines: rx }
    }

    /// The next stdout line, or `None` after `watchdog` (or at end of output).
    pub fn line(&self, watchdog: Duration) -> Option<String> {
        self.lines.recv_timeout(watchdog).ok()
    }

    /// Reads lines until one satisfies `pred`; `None` after `watchdog` per line.
    pub fn line_where(&self, watchdog: Duration, pred: impl Fn(&str) -> bool) -> Option<String> {
        while let Some(line) = self.line(watchdog) {
            if pred(&line) {
                return Some(line);
            }
        }
        None
    }

    /// Sends `signal` to the process.
    pub fn signal(&self, signal: i32) {
        // SAFETY: kill with a valid pid and signal number has no memory effects.
        unsafe {
            libc::kill(self.child.id() as i32, signal);
        }
    }

    /// Waits for the exit, at most `watchdog`; kills the process after that.
    pub fn wait(&mut self, watchdog: Duration) -> Option<ExitStatus> {
        let step = Duration::from_millis(5);
        let mut waited = Duration::ZERO;
        while waited < watchdog {
            if let Ok(Some(status)) = self.child.try_wait() {
                return Some(status);
            }
            std::thread::sleep(step);
            waited += step;
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
        None
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// Whether process `pid` still runs (a zombie no longer counts).
pub fn alive(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        // The state follows the parenthesised command name.
        Ok(stat) => stat
            .rsplit(')')
            .next()
            .is_some_and(|rest| !rest.trim_start().starts_with('Z')),
        Err(_) => false,
    }
}

/// Runs `pico` with `args` to completion (bounded by a watchdog): (status, stdout, stderr).
pub fn pico(args: &[&str]) -> (Option<i32>, String, String) {
    let mut cmd = Command::new(bin("pico"));
    cmd.arg("--config-dir")
        .arg(workspace().join("config"))
        .args(args);
    let out = cmd.output().expect("pico runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The next sample of `service` in `instance`, as JSON (`pico tap echo
/// SERVICE --json --count 1`).
pub fn tap_sample(instance: &str, service: &str) -> serde_json::Value {
    let config = config();
    let tap = Proc::start_raw(
        "pico",
        &[
            "--config-dir",
            &config,
            "tap",
            "echo",
            service,
            "--json",
            "--count",
            "1",
            "--instance",
            instance,
        ],
    );
    let line = tap
        .line(Duration::from_secs(60))
        .unwrap_or_else(|| panic!("no sample on {service} within 60 s"));
    serde_json::from_str::<serde_json::Value>(&line).expect("JSON")["sample"].clone()
}

/// What `pico status --json` says of a running set.
#[derive(Debug, Clone)]
pub struct Status(pub serde_json::Value);

impl Status {
    /// The worker `name`'s entry.
    pub fn worker(&self, name: &str) -> Option<&serde_json::Value> {
        self.0["workers"]
            .as_array()?
            .iter()
            .find(|w| w["name"] == name)
    }

    /// The worker's pid, while it runs.
    pub fn pid(&self, name: &str) -> Option<u32> {
        u32::try_from(self.worker(name)?["pid"].as_u64()?).ok()
    }

    /// The worker's state ("running", "degraded", "starting", …).
    pub fn state(&self, name: &str) -> Option<&str> {
        self.worker(name)?["state"].as_str()
    }

    /// The worker's restarts.
    pub fn restarts(&self, name: &str) -> Option<u64> {
        self.worker(name)?["restarts"].as_u64()
    }

    /// The tick of the worker's last heartbeat, while it runs.
    pub fn last_tick(&self, name: &str) -> Option<u64> {
        (self.state(name) == Some("running")).then(|| self.worker(name)?["last_tick"].as_u64())?
    }

    /// How many samples the worker has published.
    pub fn published(&self, name: &str) -> Option<u64> {
        self.worker(name)?["published"].as_u64()
    }

    /// The newest pose's localiser: variant, generation, status.
    pub fn localiser(&self) -> Option<(&str, u64, &str)> {
        let l = &self.0["localiser"];
        Some((
            l["variant"].as_str()?,
            l["generation"].as_u64()?,
            l["status"].as_str()?,
        ))
    }

    /// Whether every worker runs.
    pub fn all_running(&self) -> bool {
        self.0["workers"]
            .as_array()
            .is_some_and(|ws| ws.iter().all(|w| w["state"] == "running"))
    }

    /// Whether some worker runs.
    pub fn any_running(&self) -> bool {
        self.0["workers"]
            .as_array()
            .is_some_and(|ws| ws.iter().any(|w| w["state"] == "running"))
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:#}", self.0)
    }
}

/// Parses `key=value` fields of a probe line.
pub fn field(line: &str, key: &str) -> Option<u64> {
    line.split_whitespace()
        .find_map(|kv| kv.strip_prefix(key)?.strip_prefix('='))
        .and_then(|v| v.parse().ok())
}

/// What `pico run` left: the report, stdout and the output folder.
pub struct RunOutput {
    /// The run report.
    pub report: pico_world::report::Report,
    /// What `pico run` printed.
    pub stdout: String,
    /// The folder of the report (and the mission's snapshots).
    pub dir: PathBuf,
}

/// Runs `pico run` on `config/scenarios/<scenario>` in a fresh instance with
/// `extra` arguments, checks the exit status follows the outcome, and
/// returns what it left.
pub fn run_scenario(scenario: &str, extra: &[&str]) -> RunOutput {
    let tag = format!("{}-{}", scenario.replace(['/', '.'], "_"), extra.join("_"));
    let dir = std::env::temp_dir()
        .join(format!("pico-run-{}", std::process::id()))
        .join(tag.replace(' ', "_"));
    std::fs::create_dir_all(&dir).expect("a temporary folder");
    let instance = fresh_instance("run");
    let report = dir.join("report.json");
    let path = workspace().join("config/scenarios").join(scenario);
    let mut args = vec![
        "run",
        path.to_str().expect("a UTF-8 path"),
        "--instance",
        &instance,
        "--report",
        report.to_str().expect("a UTF-8 path"),
    ];
    args.extend_from_slice(extra);
    let (code, out, err) = pico(&args);
    let text = std::fs::read_to_string(&report)
        .unwrap_or_else(|_| panic!("no report from {scenario} {extra:?}: {out}{err}"));
    let report: pico_world::report::Report = serde_json::from_str(&text).expect("a run report");
    assert_eq!(
        code,
        Some(if report.outcome == pico_world::report::Outcome::Success {
            0
        } else {
            1
        }),
        "exit status follows the outcome: {out}{err}"
    );
    RunOutput {
        report,
        stdout: out,
        dir,
    }
}

/// How long the set helpers wait for a set to answer.
const SET_WATCHDOG: Duration = Duration::from_secs(20);

/// The workspace's `config/`, as a string.
pub fn config() -> String {
    workspace().join("config").display().to_string()
}

/// Starts `pico up SET` in `instance` and waits until `pico status` answers.
pub fn up(set: &str, instance: &str) -> Proc {
    let config = config();
    let p = Proc::start_raw(
        "pico",
        &["--config-dir", &config, "up", set, "--instance", instance],
    );
    let t0 = Instant::now();
    while t0.elapsed() < SET_WATCHDOG {
        let (code, out, _) = pico(&["status", "--instance", instance]);
        if code == Some(0)
            && out
                .lines()
                .skip(2)
                .filter(|l| !l.starts_with("localiser:"))
                .all(|l| l.contains("running"))
            && out.lines().count() >= 4
        {
            return p;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    panic!("the set did not come up");
}

/// `pico status --json` of `instance`, which must answer.
pub fn status(instance: &str) -> Status {
    try_status(instance).unwrap_or_else(|e| panic!("pico status: {e}"))
}

/// `pico status --json` of `instance`, or what went wrong (no set runs
/// there yet).
pub fn try_status(instance: &str) -> Result<Status, String> {
    let (code, out, err) = pico(&["status", "--json", "--instance", instance]);
    if code != Some(0) {
        return Err(err);
    }
    serde_json::from_str(&out)
        .map(Status)
        .map_err(|e| format!("not JSON ({e}): {out}"))
}

/// Polls `pico status` until `worker` runs with a pid other than `old`.
pub fn replaced(instance: &str, worker: &str, old: u32) -> Option<(u32, Duration)> {
    let t0 = Instant::now();
    while t0.elapsed() < SET_WATCHDOG {
        let s = status(instance);
        if let Some(pid) = s.pid(worker)
            && pid != old
            && s.state(worker) == Some("running")
        {
            return Some((pid, t0.elapsed()));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    None
}

/// `pico stop`, then waits for `pico up` to exit successfully.
pub fn stop(instance: &str, mut up: Proc) {
    let (code, _, err) = pico(&["stop", "--instance", instance]);
    assert_eq!(code, Some(0), "{err}");
    let status = up
        .wait(SET_WATCHDOG)
        .expect("pico up exits after pico stop");
    assert!(status.success(), "{status:?}");
}

/// The path of `config/scenarios/<name>`, as a string.
pub fn scenario_path(name: &str) -> String {
    workspace()
        .join("config/scenarios")
        .join(name)
        .display()
        .to_string()
}

/// Writes a hospital scenario with nothing to do but wait `time_limit_s`
/// (for sets whose mission keeps PICO still) into `dir`; returns its path.
pub fn still_scenario(dir: &std::path::Path, time_limit_s: u32) -> PathBuf {
    let scenario = dir.join("still.toml");
    std::fs::write(
        &scenario,
        format!(
            "name = \"still\"\nchallenge = \"hospital\"\nmap = \"{}\"\ncabinets = [0]\ntime_limit_s = {time_limit_s}\n[start]\nyaw = \"random\"\n",
            workspace().join("maps/hospital-2019.json").display()
        ),
    )
    .expect("a scenario file");
    scenario
}

/// A finished process's status and everything it printed, stdout first.
pub fn status_and_text(out: &std::process::Output) -> (Option<i32>, String) {
    (
        out.status.code(),
        format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ),
    )
}

/// The run report at `p` without its wall-clock figures
/// ([`pico_world::report::Report::without_wall_clock`]).
pub fn report_less_wall_time(p: &std::path::Path) -> pico_world::report::Report {
    let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let r: pico_world::report::Report = serde_json::from_str(&text).expect("a run report");
    r.without_wall_clock()
}

/// The Python of the test tools' own environment, with the `mcap` reader,
/// the `websockets` client and Cyclone DDS: `scripts/test-deps` installs them once (from
/// PyPI) under the target directory.
pub fn test_python() -> PathBuf {
    let target = bin_dir().parent().map(PathBuf::from).unwrap_or_default();
    let out = Command::new(workspace().join("scripts/test-deps"))
        .arg(&target)
        .output()
        .expect("scripts/test-deps runs");
    assert!(
        out.status.success(),
        "scripts/test-deps failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    PathBuf::from(String::from_utf8_lossy(&out.stdout).trim())
}

/// Runs `tests/py/SCRIPT ARGS…` with [`test_python`]; its JSON output.
pub fn python_json(script: &str, args: &[&str]) -> serde_json::Value {
    let out = Command::new(test_python())
        .arg(workspace().join("tests/py").join(script))
        .args(args)
        .output()
        .expect("python runs");
    assert!(
        out.status.success(),
        "{script} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON from the script")
}

/// Starts `pico run config/scenarios/SCENARIO --seed SEED` in lockstep in
/// `instance`, writing its report to `report`.
pub fn start_run(scenario: &str, seed: u64, instance: &str, report: &std::path::Path) -> Proc {
    let (config, path, seed) = (config(), scenario_path(scenario), seed.to_string());
    let report = report.to_str().expect("a UTF-8 path");
    Proc::start_raw(
        "pico",
        &[
            "--config-dir",
            &config,
            "run",
            &path,
            "--seed",
            &seed,
            "--instance",
            instance,
            "--report",
            report,
        ],
    )
}
