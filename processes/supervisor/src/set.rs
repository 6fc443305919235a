//! Process sets: which workers make up a robot, how to start them and how to
//! restart them. Files are `config/sets/<name>.toml`, named by file stem.

use pico_harness::config::{self, ConfigError};
use pico_ipc_types::ring;
use pico_ipc_types::topics::roles;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// When a worker that exited is started again (Erlang/OTP's restart types).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Restart {
    /// Always restarted.
    Permanent,
    /// Restarted only when it exits abnormally (a signal or a non-zero status).
    Transient,
    /// Never restarted.
    Temporary,
}

/// One worker of a set.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub struct WorkerSpec {
    /// The worker's name in the set (unique).
    pub name: String,
    /// The binary: a name found beside the `pico` binary, or a path.
    pub binary: String,
    /// For a wrapper (a shell script, a debugger) that runs one of the
    /// ring's binaries: that binary, by which the ring knows the worker.
    #[serde(default)]
    pub runs: Option<String>,
    /// Extra arguments.
    #[serde(default)]
    pub args: Vec<String>,
    /// Restart policy.
    #[serde(default = "default_restart")]
    pub restart: Restart,
    /// Whether this worker is the robot's base (the simulator): it receives the
    /// scenario and output arguments, and when it exits by itself the run is over.
    #[serde(default)]
    pub base: bool,
    /// Heartbeat deadline for this worker in ms (default: the set's).
    pub heartbeat_timeout_ms: Option<u64>,
    /// Whether this worker only watches the set (a recorder): never a
    /// target of `--chaos`.
    #[serde(default)]
    pub observer: bool,
}

fn default_restart() -> Restart {
    Restart::Permanent
}

impl WorkerSpec {
    /// The worker's role in the ring ([`pico_ipc_types::topics::roles`]),
    /// by its binary and arguments; `None` for a process the ring does not
    /// know (a recorder).
    pub fn role(&self) -> Option<u32> {
        self.spec().map(|s| s.role)
    }

    /// The worker's spec in the ring, by the binary it runs and its arguments.
    pub fn spec(&self) -> Option<&'static ring::Spec> {
        ring::spec_for(self.runs.as_ref().unwrap_or(&self.binary), &self.args)
    }
}

/// Supervision parameters of a set.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub struct Supervision {
    /// A heartbeat older than this means the worker hangs: kill and restart.
    #[serde(default = "d_heartbeat_timeout")]
    pub heartbeat_timeout_ms: u64,
    /// How long a started worker may take to send its first heartbeat.
    #[serde(default = "d_ready_timeout")]
    pub ready_timeout_ms: u64,
    /// More than this many restarts within `intensity-period-s` stops the set.
    #[serde(default = "d_intensity")]
    pub intensity: u32,
    /// The window of the restart intensity.
    #[serde(default = "d_period")]
    pub intensity_period_s: f64,
    /// First restart delay; doubles with each restart in the window.
    #[serde(default = "d_backoff")]
    pub backoff_initial_ms: u64,
    /// Longest restart delay.
    #[serde(default = "d_backoff_max")]
    pub backoff_max_ms: u64,
    /// Standing still this long (sim time) raises an alert for the mission.
    #[serde(default = "d_warn")]
    pub standstill_warn_s: f64,
    /// Standing still this long escalates: restart a stale worker, then a
    /// recovery motion through drive.
    #[serde(default = "d_escalate")]
    pub standstill_escalate_s: f64,
}

fn d_heartbeat_timeout() -> u64 {
    1000
}
fn d_ready_timeout() -> u64 {
    10_000
}
fn d_intensity() -> u32 {
    5
}
fn d_period() -> f64 {
    10.0
}
fn d_backoff() -> u64 {
    20
}
fn d_backoff_max() -> u64 {
    2000
}
fn d_warn() -> f64 {
    15.0
}
fn d_escalate() -> f64 {
    20.0
}

impl Default for Supervision {
    fn default() -> Self {
        Self {
            heartbeat_timeout_ms: d_heartbeat_timeout(),
            ready_timeout_ms: d_ready_timeout(),
            intensity: d_intensity(),
            intensity_period_s: d_period(),
            backoff_initial_ms: d_backoff(),
            backoff_max_ms: d_backoff_max(),
            standstill_warn_s: d_warn(),
            standstill_escalate_s: d_escalate(),
        }
    }
}

impl config::Bounded for RawSet {
    fn ranges() -> Vec<config::Range> {
        use config::range;
        vec![
            range("supervision.heartbeat-timeout-ms", 50.0, 60_000.0),
            range("supervision.ready-timeout-ms", 100.0, 600_000.0),
            range("supervision.intensity", 0.0, 1000.0),
            range("supervision.intensity-period-s", 0.1, 3600.0),
            range("supervision.backoff-initial-ms", 1.0, 60_000.0),
            range("supervision.backoff-max-ms", 1.0, 600_000.0),
            range("supervision.standstill-warn-s", 0.1, 29.9),
            range("supervision.standstill-escalate-s", 0.1, 29.9),
            range("worker.heartbeat-timeout-ms", 50.0, 60_000.0),
        ]
    }
}

#[derive(Debug, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
struct RawSet {
    name: String,
    scenario: Option<String>,
    #[serde(default)]
    robot: bool,
    #[serde(default)]
    supervision: Supervision,
    #[serde(rename = "worker")]
    workers: Vec<WorkerSpec>,
}

/// A validated process set.
#[derive(Debug, Clone)]
pub struct ProcessSet {
    /// The set file.
    pub path: PathBuf,
    /// The set's name.
    pub name: String,
    /// The scenario the base loads unless told otherwise.
    pub scenario: Option<PathBuf>,
    /// The base is a bridge to a real robot (`robot = true`): the set runs
    /// in real time only, its base takes no scenario, and `pico up
    /// --robot/--master` choose the robot's profile and ROS master.
    pub robot: bool,
    /// Supervision parameters.
    pub supervision: Supervision,
    /// Workers, in start order (stopped in reverse).
    pub workers: Vec<WorkerSpec>,
}

impl ProcessSet {
    /// Finds a set by name (`config/sets/<name>.toml` under `config_dir`) or path.
    pub fn find(name_or_path: &str, config_dir: &Path) -> PathBuf {
        config_file(name_or_path, config_dir, "sets")
    }

    /// Loads and validates a set file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let raw: RawSet = config::load(path)?;
        let invalid = |key: &str, message: String| ConfigError::Invalid {
            path: path.to_owned(),
            key: key.to_owned(),
            message,
        };
        if raw.workers.is_empty() {
            return Err(invalid("worker", "expected at least one [[worker]]".into()));
        }
        let mut seen = std::collections::BTreeSet::new();
        for (i, w) in raw.workers.iter().enumerate() {
            if !seen.insert(w.name.clone()) {
                return Err(invalid(
                    &format!("worker[{i}].name"),
                    format!("`{}` names two workers", w.name),
                ));
            }
            if w.name.is_empty()
                || w.name.len() > 32
                || !w
                    .name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
            {
                return Err(invalid(
                    &format!("worker[{i}].name"),
                    "expected 1-32 letters, digits, `-` or `_`".into(),
                ));
            }
        }
        if raw.robot && !raw.workers.iter().any(|w| w.base) {
            return Err(invalid(
                "robot",
                "a robot set needs its bridge as the base (`base = true`)".into(),
            ));
        }
        if raw.workers.iter().filter(|w| w.base).count() > 1 {
            return Err(invalid(
                "worker.base",
                "at most one worker can be the base".into(),
            ));
        }
        let s = &raw.supervision;
        if !(s.intensity_period_s.is_finite() && s.intensity_period_s > 0.0) {
            return Err(invalid(
                "supervision.intensity-period-s",
                "expected a positive number of seconds".into(),
            ));
        }
        if !(s.standstill_warn_s > 0.0
            && s.standstill_escalate_s > s.standstill_warn_s
            && s.standstill_escalate_s < pico_world::MAX_STANDSTILL_S)
        {
            return Err(invalid(
                "supervision.standstill-escalate-s",
                "expected 0 < standstill-warn-s < standstill-escalate-s < 30 (the no-stall rule)"
                    .into(),
            ));
        }
        let dir = path.parent().unwrap_or(Path::new("."));
        let set = Self {
            path: path.to_owned(),
            name: raw.name,
            scenario: raw.scenario.map(|s| dir.join(s)),
            robot: raw.robot,
            supervision: raw.supervision,
            workers: raw.workers,
        };
        // A set of the ring's own processes must make a sound graph (a set
        // of other programs, a test's, is not judged).
        if let Ok(specs) = set.ring() {
            let problems = ring::check(&specs);
            if !problems.is_empty() {
                let said: Vec<String> = problems.iter().map(ToString::to_string).collect();
                return Err(invalid("worker", said.join("; ")));
            }
        }
        Ok(set)
    }

    /// The ring's spec of each worker ([`pico_ipc_types::ring`]), in start
    /// order; `Err` names the first worker the ring does not know.
    pub fn ring(&self) -> Result<Vec<&'static ring::Spec>, String> {
        self.workers
            .iter()
            .map(|w| {
                w.spec().ok_or_else(|| {
                    format!(
                        "worker `{}` runs `{}`, which the ring does not know",
                        w.name, w.binary
                    )
                })
            })
            .collect()
    }

    /// Expands the `{name}` placeholders of every worker's arguments with
    /// `vars`, so a worker's command line is final; an unknown placeholder, or
    /// one this launch has no value for, is an error naming the worker.
    pub fn expand(&mut self, vars: &ArgVars) -> Result<(), String> {
        for w in &mut self.workers {
            w.args = vars
                .expand(&w.args)
                .map_err(|e| format!("{}: worker `{}`: {e}", self.path.display(), w.name))?;
        }
        Ok(())
    }

    /// Gives the base worker `option value` (replacing its own value).
    pub fn set_base_option(&mut self, option: &str, value: &str) -> Result<(), String> {
        let w = self
            .workers
            .iter_mut()
            .find(|w| w.base)
            .ok_or_else(|| format!("set `{}` has no base worker", self.name))?;
        w.args = with_option(&w.args, option, value);
        Ok(())
    }

    /// Why this set cannot run in lockstep, if it cannot.
    pub fn lockstep_refusal(&self) -> Option<String> {
        self.robot.then(|| {
            format!(
                "set `{}` drives a real robot through a bridge (`robot = true` in {}): it runs in real time only, since nobody can hold a robot's time; start it with `pico up {}`",
                self.name,
                self.path.display(),
                self.name
            )
        })
    }

    /// Starts the localiser with `--variant variant` instead of its own.
    pub fn set_localiser(&mut self, variant: &str) -> Result<(), String> {
        let w = self
            .workers
            .iter_mut()
            .find(|w| w.role() == Some(roles::LOCALISER))
            .ok_or_else(|| format!("set `{}` has no localiser", self.name))?;
        w.args = with_variant(&w.args, variant);
        Ok(())
    }

    /// Whether the set has a worker of `role`.
    pub fn has(&self, role: u32) -> bool {
        self.workers.iter().any(|w| w.role() == Some(role))
    }

    /// The heartbeat deadline of `worker`.
    pub fn heartbeat_timeout(&self, worker: &WorkerSpec) -> Duration {
        Duration::from_millis(
            worker
                .heartbeat_timeout_ms
                .unwrap_or(self.supervision.heartbeat_timeout_ms),
        )
    }
}

/// A configuration file named on the command line: `name_or_path` itself
/// when it is a `.toml` path or exists, else `config_dir/folder/<name>.toml`.
pub fn config_file(name_or_path: &str, config_dir: &Path, folder: &str) -> PathBuf {
    let direct = PathBuf::from(name_or_path);
    if direct.extension().is_some_and(|e| e == "toml") || direct.exists() {
        direct
    } else {
        config_dir.join(folder).join(format!("{name_or_path}.toml"))
    }
}

/// `args` with the value of `--variant` replaced by `variant` (or the option
/// added).
pub fn with_variant(args: &[String], variant: &str) -> Vec<String> {
    with_option(args, "--variant", variant)
}

/// `args` with the value of option `name` replaced by `value` (or the
/// option added at the end).
pub fn with_option(args: &[String], name: &str, value: &str) -> Vec<String> {
    let mut out = Vec::with_capacity(args.len() + 2);
    let mut found = false;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        if a == name {
            found = true;
            it.next();
            out.push(a.clone());
            out.push(value.to_owned());
        } else if a.strip_prefix(name).is_some_and(|r| r.starts_with('=')) {
            found = true;
            out.push(format!("{name}={value}"));
        } else {
            out.push(a.clone());
        }
    }
    if !found {
        out.push(name.to_owned());
        out.push(value.to_owned());
    }
    out
}

/// The placeholders a worker argument may be: the whole argument `{map}`,
/// `{pointmap}`, `{cabinets}` (one argument per cabinet) or `{out-dir}`, or
/// `{config-dir}` at its start (`{config-dir}/localiser-seed.toml`).
pub const PLACEHOLDERS: [&str; 5] = ["map", "pointmap", "cabinets", "out-dir", "config-dir"];

/// Values for the placeholders of worker arguments, from the scenario and
/// the command line.
#[derive(Debug, Clone, Default)]
pub struct ArgVars(Vec<(&'static str, Vec<String>)>);

impl ArgVars {
    /// Gives `name` (one of [`PLACEHOLDERS`]) its values.
    pub fn set(&mut self, name: &'static str, values: Vec<String>) {
        self.0.retain(|(k, _)| *k != name);
        self.0.push((name, values));
    }

    /// `args` with every placeholder replaced by its values.
    pub fn expand(&self, args: &[String]) -> Result<Vec<String>, String> {
        let mut out = Vec::with_capacity(args.len());
        for a in args {
            if let Some(rest) = a.strip_prefix("{config-dir}") {
                let Some((_, dir)) = self.0.iter().find(|(k, _)| *k == "config-dir") else {
                    return Err("`{config-dir}` has no value here".into());
                };
                out.push(format!("{}{rest}", dir.concat()));
                continue;
            }
            let Some(name) = a.strip_prefix('{').and_then(|a| a.strip_suffix('}')) else {
                out.push(a.clone());
                continue;
            };
            if !PLACEHOLDERS.contains(&name) {
                return Err(format!(
                    "unknown placeholder `{a}`: expected one of {}",
                    PLACEHOLDERS.map(|p| format!("{{{p}}}")).join(", ")
                ));
            }
            let Some((_, values)) = self.0.iter().find(|(k, _)| *k == name) else {
                return Err(format!(
                    "`{a}` has no value here: the scenario gives none (a hospital scenario gives map, pointmap and cabinets)"
                ));
            };
            out.extend(values.iter().cloned());
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<ProcessSet, ConfigError> {
        static N: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
        let dir = std::env::temp_dir().join(format!("pico-set-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let path = dir.join(format!("s{n}.toml"));
        std::fs::write(&path, text).unwrap();
        ProcessSet::load(&path)
    }

    #[test]
    fn every_shipped_set_is_a_sound_ring() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/sets");
        let mut n = 0;
        for f in std::fs::read_dir(&dir).unwrap() {
            let path = f.unwrap().path();
            let set = ProcessSet::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let specs = set
                .ring()
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            assert_eq!(ring::check(&specs), vec![], "{}", path.display());
            n += 1;
        }
        assert!(n >= 10, "{n} sets");
    }

    #[test]
    fn a_set_whose_ring_is_unsound_is_refused() {
        let worker = |name: &str, binary: &str, args: &str| {
            format!("[[worker]]\nname = \"{name}\"\nbinary = \"{binary}\"\nargs = [{args}]\n")
        };
        let base = worker("sim", "pico-sim", "") + "base = true\n";
        let perception = worker("perception", "pico-perception", "");
        let detection = worker("detection", "pico-detection", "");
        let odometry = worker("localiser", "pico-localiser", "\"--variant\", \"odometry\"");
        let second = worker("second", "pico-localiser", "\"--variant\", \"corners\"");
        let mission = worker("mission", "pico-mission", "\"--chart\", \"escape\"");
        let drive = worker("drive", "pico-drive", "");
        let sound = [&base, &perception, &detection, &odometry, &mission, &drive];
        let text = |workers: &[&String]| {
            "name = \"t\"\n".to_owned() + &workers.iter().map(|w| w.as_str()).collect::<String>()
        };
        assert!(parse(&text(&sound)).is_ok());
        // A second localiser: two publishers of the pose.
        let mut two = sound.to_vec();
        two.push(&second);
        let e = parse(&text(&two)).unwrap_err().to_string();
        assert!(e.contains("world/pose has 2 publishers"), "{e}");
        // No detection: the localiser's and the mission's features unfed.
        let unfed: Vec<&String> = sound.iter().copied().filter(|w| *w != &detection).collect();
        let e = parse(&text(&unfed)).unwrap_err().to_string();
        assert!(
            e.contains(
                "mission (escape) reads detection/features, which nothing in the set writes"
            ),
            "{e}"
        );
    }

    #[test]
    fn a_wrapped_worker_is_known_by_the_binary_it_runs() {
        let worker = |name: &str, binary: &str, args: &str| {
            format!("[[worker]]\nname = \"{name}\"\nbinary = \"{binary}\"\nargs = [{args}]\n")
        };
        let rest = worker("sim", "pico-sim", "")
            + "base = true\n"
            + &worker("perception", "pico-perception", "")
            + &worker("detection", "pico-detection", "")
            + &worker("mission", "pico-mission", "\"--chart\", \"escape\"")
            + &worker("drive", "pico-drive", "");
        let wrapped = worker(
            "loc",
            "/bin/sh",
            "\"-c\", \"exec pico-localiser \\\"$@\\\"\", \"sh\", \"--variant\", \"odometry\"",
        ) + "runs = \"pico-localiser\"\n";
        let set = parse(&format!("name = \"t\"\n{wrapped}{rest}")).unwrap();
        assert_eq!(set.workers[0].role(), Some(roles::LOCALISER));
        assert!(set.has(roles::LOCALISER));
        // Its graph is checked: a second localiser beside it is refused.
        let second = worker("other", "pico-localiser", "\"--variant\", \"corners\"");
        let e = parse(&format!("name = \"t\"\n{wrapped}{second}{rest}"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("world/pose has 2 publishers"), "{e}");
        // Without `runs`, the ring does not know it.
        let bare = wrapped.replace("runs = \"pico-localiser\"\n", "");
        let set = parse(&format!("name = \"t\"\n{bare}{rest}")).unwrap();
        assert_eq!(set.workers[0].role(), None);
        assert!(!set.has(roles::LOCALISER));
    }

    #[test]
    fn a_valid_set_loads_with_defaults() {
        let set =
            parse("name = \"t\"\n[[worker]]\nname = \"a\"\nbinary = \"pico-probe\"\n").unwrap();
        assert_eq!(set.workers[0].restart, Restart::Permanent);
        assert_eq!(set.supervision.heartbeat_timeout_ms, 1000);
    }

    #[test]
    fn bad_sets_are_refused_with_the_key() {
        let e = parse(
            "name = \"t\"\n[[worker]]\nname = \"a\"\nbinary = \"x\"\nrestrt = \"permanent\"\n",
        )
        .unwrap_err();
        assert!(e.to_string().contains("unknown field `restrt`"), "{e}");
        let e = parse("name = \"t\"\n[[worker]]\nname = \"a\"\nbinary = \"x\"\n[[worker]]\nname = \"a\"\nbinary = \"y\"\n").unwrap_err();
        assert!(e.to_string().contains("worker[1].name"), "{e}");
        let e = parse("name = \"t\"\n[supervision]\nstandstill-warn-s = 15\nstandstill-escalate-s = 40\n[[worker]]\nname = \"a\"\nbinary = \"x\"\n").unwrap_err();
        assert!(e.to_string().contains("standstill-escalate-s"), "{e}");
    }

    #[test]
    fn placeholders_expand_and_unknown_ones_are_refused() {
        let mut vars = ArgVars::default();
        vars.set("map", vec!["/m.json".into()]);
        vars.set("cabinets", vec!["0".into(), "1".into()]);
        let args: Vec<String> = ["--map", "{map}", "--cabinets", "{cabinets}", "x{map}"]
            .map(String::from)
            .into();
        assert_eq!(
            vars.expand(&args).unwrap(),
            ["--map", "/m.json", "--cabinets", "0", "1", "x{map}"]
        );
        let e = vars.expand(&["{mapp}".to_owned()]).unwrap_err();
        assert!(e.contains("unknown placeholder `{mapp}`"), "{e}");
        let e = vars.expand(&["{pointmap}".to_owned()]).unwrap_err();
        assert!(e.contains("no value"), "{e}");
    }

    #[test]
    fn every_supervision_number_has_a_documented_range() {
        use pico_harness::config::Bounded;
        let gaps = pico_harness::config::undocumented(&RawSet::ranges());
        assert!(gaps.is_empty(), "{gaps:#?}");
    }

    #[test]
    fn the_project_sets_load() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/sets");
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            ProcessSet::load(&path).unwrap_or_else(|e| panic!("{e}"));
        }
    }
}
