//! `pico run` (one challenge in lockstep, to its end) and `pico up` (a set in
//! real time until stopped).

use crate::set::{ArgVars, LOCALISER_WORKER, ProcessSet};
use crate::supervise::{Launch, Outcome, StopCause, supervise};
use pico_harness::{ClockMode, Instance};
use pico_world::report::{Outcome as ReportOutcome, Report};
use pico_world::{Challenge, Scenario};
use std::path::{Path, PathBuf};

/// What `pico run` was asked.
#[derive(Debug, Clone, Default)]
pub struct RunRequest {
    /// The scenario file.
    pub scenario: PathBuf,
    /// The process set (default: the scenario's challenge).
    pub set: Option<String>,
    /// Cabinet order override.
    pub cabinets: Option<Vec<u32>>,
    /// Seed override.
    pub seed: Option<u64>,
    /// Real time instead of lockstep.
    pub realtime: bool,
    /// Report path (default `out/<scenario>-seed<N>/report.json`).
    pub report: Option<PathBuf>,
    /// Picture path (default beside the report).
    pub picture: Option<PathBuf>,
    /// Trace path.
    pub trace: Option<PathBuf>,
    /// Instance (default `run-<pid>`).
    pub instance: Option<String>,
    /// Localiser variant to start with (default: the set's).
    pub localiser: Option<String>,
    /// Hot-swap the localiser to a variant at a tick.
    pub swap_at: Option<(u64, String)>,
    /// Faults to inject (`kill:every=20s,…`).
    pub chaos: Option<String>,
    /// Record every service from the first tick into this file.
    pub record: Option<PathBuf>,
    /// The point map, in place of the scenario's.
    pub pointmap: Option<PathBuf>,
    /// The lockstep ring's spin, µs (0: none; None: [`default_spin_us`]).
    pub spin_us: Option<u64>,
    /// Where `config/` is.
    pub config_dir: PathBuf,
    /// Where the worker binaries are.
    pub bin_dir: PathBuf,
}

/// How long a lockstep run's stages spin before they block when `--spin-us`
/// is not given: [`DEFAULT_SPIN_US`] where the machine has more than one CPU.
/// The ring is a chain, one stage working at a time, so a run on its own
/// leaves a CPU for the next stage to poll on; on one CPU the poll would only
/// take turns with the work.
pub fn default_spin_us() -> u64 {
    match std::thread::available_parallelism() {
        Ok(n) if n.get() > 1 => DEFAULT_SPIN_US,
        _ => 0,
    }
}

/// The default lockstep spin, µs: well over a tick's trip round the ring
/// (a fraction of a millisecond), so that a stage's next input comes while it
/// polls, and short beside a heartbeat, so that a ring that stopped is soon
/// waited for in the kernel.
pub const DEFAULT_SPIN_US: u64 = 3000;

/// Why `pico run` or `pico up` could not even start (exit status 2).
#[derive(Debug, thiserror::Error)]
pub enum BadInput {
    /// The scenario or its map is unusable.
    #[error(transparent)]
    World(#[from] pico_world::WorldError),
    /// The set file is unusable.
    #[error(transparent)]
    Set(#[from] pico_harness::config::ConfigError),
    /// The instance name is invalid.
    #[error(transparent)]
    Instance(#[from] pico_harness::InstanceError),
    /// A cabinet id that the map does not have.
    #[error("--cabinets: cabinet {0} does not exist: the map has cabinets 0..{1}")]
    Cabinet(u32, usize),
    /// Something else wrong with the request.
    #[error("{0}")]
    Other(String),
}

/// The result of a run: its report (as JSON) and the exit status to give.
#[derive(Debug)]
pub struct RunResult {
    /// The final report.
    pub report: Report,
    /// Where it was written.
    pub report_path: PathBuf,
    /// Where the picture was written.
    pub picture_path: PathBuf,
    /// Exit status: 0 success, 1 otherwise.
    pub exit: u8,
}

/// `p` made absolute (as it is when that fails).
pub fn abs(p: &Path) -> PathBuf {
    std::path::absolute(p).unwrap_or_else(|_| p.to_owned())
}

/// A run checked and ready to start.
struct Prepared {
    banner: String,
    scenario: String,
    seed: u64,
    launch: Launch,
    sim_report: PathBuf,
    report_path: PathBuf,
    picture_path: PathBuf,
}

/// Checks everything a run would read — the scenario, its map and point
/// map, the set, every worker's configuration and input files (each worker
/// started with `--check`) — and starts nothing (`pico run --check`).
pub fn check(req: &RunRequest) -> Result<(), anyhow::Error> {
    // A point map built for the check goes to a scratch folder removed
    // afterwards: `--check` writes nothing.
    let scratch = std::env::temp_dir().join(format!("pico-check-{}", std::process::id()));
    let checked = prepare(req, Some(&scratch)).map(|_| ());
    let _ = std::fs::remove_dir_all(&scratch);
    checked
}

/// Runs one challenge under the supervisor and returns its outcome.
pub fn run(req: &RunRequest) -> Result<RunResult, anyhow::Error> {
    let prepared = prepare(req, None)?;
    crate::say!("{}", prepared.banner);
    // Only now that everything checked out: the output folders.
    for p in [&prepared.report_path, &prepared.picture_path] {
        if let Some(dir) = p.parent() {
            std::fs::create_dir_all(dir)
                .map_err(|e| BadInput::Other(format!("cannot create {}: {e}", dir.display())))?;
        }
    }
    let outcome = supervise(&prepared.launch)?;
    finish(outcome, prepared)
}

/// Everything a run needs, checked; with `scratch` (a check), files made
/// for the workers go there, and no instance directory is made.
fn prepare(req: &RunRequest, scratch: Option<&Path>) -> Result<Prepared, anyhow::Error> {
    let scenario = Scenario::load_with_pointmap(&req.scenario, req.seed, req.pointmap.as_deref())
        .map_err(BadInput::from)?;
    let n_cabinets = scenario.map.cabinets.len();
    if let Some(&c) = req
        .cabinets
        .iter()
        .flatten()
        .find(|&&c| c as usize >= n_cabinets)
    {
        return Err(BadInput::Cabinet(c, n_cabinets).into());
    }
    let set_name = req.set.clone().unwrap_or_else(|| match scenario.challenge {
        Challenge::Escape => "escape".into(),
        Challenge::Hospital => "hospital".into(),
    });
    let set_path = ProcessSet::find(&set_name, &req.config_dir);
    if !set_path.exists() {
        return Err(BadInput::Other(format!(
            "no process set `{set_name}`: {} does not exist",
            set_path.display()
        ))
        .into());
    }
    let mut set = ProcessSet::load(&set_path).map_err(BadInput::from)?;
    if let Some(why) = set.lockstep_refusal() {
        // A run is judged by the simulator's referee, which a robot set
        // has not got: lockstep is refused for the reason, real time is
        // `pico up`'s.
        return Err(BadInput::Other(if req.realtime {
            format!("{why}; `pico run` judges a run by the simulator's referee, which a robot set has not got")
        } else {
            why
        })
        .into());
    }
    let instance_name = req
        .instance
        .clone()
        .unwrap_or_else(|| format!("run-{}", std::process::id()));
    let instance = Instance::new(&instance_name).map_err(BadInput::from)?;
    let out_dir = PathBuf::from("out").join(format!("{}-seed{}", scenario.name, scenario.seed));
    let report_path = abs(&req
        .report
        .clone()
        .unwrap_or_else(|| out_dir.join("report.json")));
    let picture_path = abs(&req
        .picture
        .clone()
        .unwrap_or_else(|| report_path.with_file_name("run.svg")));
    let sim_report = report_path.with_extension("sim.json");
    let mut base_args = vec![
        "--scenario".to_owned(),
        abs(&req.scenario).display().to_string(),
        "--seed".to_owned(),
        scenario.seed.to_string(),
        "--report".to_owned(),
        sim_report.display().to_string(),
        "--picture".to_owned(),
        picture_path.display().to_string(),
    ];
    if let Some(c) = &req.cabinets {
        base_args.push("--cabinets".into());
        base_args.extend(c.iter().map(u32::to_string));
    }
    if let Some(t) = &req.trace {
        base_args.push("--trace".into());
        base_args.push(abs(t).display().to_string());
    }
    // A hospital scenario without a point map plans on one built from its
    // map, written beside the report for the planner and the mission, named
    // after it (the runs of a campaign share one folder and run at once).
    let mut scenario = scenario;
    if let Some(built) = scenario.built_pointmap.take() {
        let stem = report_path
            .file_stem()
            .map_or_else(|| "report".into(), |s| s.to_string_lossy());
        let name = format!("{stem}.pointmap.json");
        let file = match scratch {
            Some(dir) => dir.join(name),
            None => report_path.with_file_name(name),
        };
        write_built_pointmap(&built, &file, "built by pico from the map")?;
        scenario.pointmap = Some(file);
    }
    if let Some(pm) = &scenario.pointmap {
        base_args.push("--pointmap".into());
        base_args.push(abs(pm).display().to_string());
    }
    let cabinets = req
        .cabinets
        .clone()
        .unwrap_or_else(|| scenario.cabinets.clone());
    let mut vars = scenario_vars(&scenario);
    vars.set("cabinets", cabinets.iter().map(u32::to_string).collect());
    vars.set(
        "out-dir",
        vec![
            report_path
                .parent()
                .unwrap_or(Path::new("."))
                .display()
                .to_string(),
        ],
    );
    vars.set(
        "config-dir",
        vec![abs(&req.config_dir).display().to_string()],
    );
    set.expand(&vars).map_err(BadInput::Other)?;
    if let Some(v) = &req.localiser {
        if !pico_ipc_types::LOCALISER_VARIANTS.contains(&v.as_str()) {
            return Err(BadInput::Other(format!(
                "--localiser {v}: expected one of {}",
                pico_ipc_types::LOCALISER_VARIANTS.join(", ")
            ))
            .into());
        }
        set.set_variant(LOCALISER_WORKER, v)
            .map_err(BadInput::Other)?;
    }
    if let Some(file) = &req.record {
        if file.exists() {
            return Err(BadInput::Other(format!(
                "--record {}: the file exists; a recording never overwrites one",
                file.display()
            ))
            .into());
        }
        set.workers
            .insert(0, recorder(file, &req.scenario, &instance_name));
        // In lockstep the simulator then never runs ahead of the recorder.
        base_args.push("--await-recorder".into());
    }
    let chaos = req
        .chaos
        .as_deref()
        .map(|spec| crate::chaos::Chaos::parse(spec, scenario.seed))
        .transpose()
        .map_err(BadInput::Other)?;
    let banner = format!(
        "pico run: {} ({:?}), seed {}, set `{}`, instance `{}`{}",
        scenario.name,
        scenario.challenge,
        scenario.seed,
        set.name,
        instance_name,
        if scenario.challenge == Challenge::Hospital {
            format!(", cabinets {cabinets:?}")
        } else {
            String::new()
        }
    );
    let launch = Launch {
        set,
        instance: instance_name,
        clock: if req.realtime {
            ClockMode::Realtime
        } else {
            ClockMode::Lockstep
        },
        bin_dir: req.bin_dir.clone(),
        base_args,
        print_mission: true,
        worker_log: Some("warn".into()),
        swap_at: req.swap_at.clone(),
        chaos,
        about: crate::about::About {
            set: set_name.clone(),
            scenario: Some(abs(&req.scenario)),
            map: scenario.map_path.as_deref().map(abs),
            seed: Some(scenario.seed),
        },
        watch_standstill: true,
        spin_us: if req.realtime {
            0
        } else {
            req.spin_us.unwrap_or_else(default_spin_us)
        },
    };
    crate::supervise::preflight(&launch).map_err(BadInput::Other)?;
    // Last, once every input is good: the instance's directories, which
    // must be the user's own (exit 2 if not). A check makes none.
    if scratch.is_none() {
        instance.prepare().map_err(BadInput::from)?;
    }
    Ok(Prepared {
        banner,
        scenario: scenario.name.clone(),
        seed: scenario.seed,
        launch,
        sim_report,
        report_path,
        picture_path,
    })
}

fn finish(outcome: Outcome, prepared: Prepared) -> Result<RunResult, anyhow::Error> {
    let Prepared {
        sim_report,
        report_path,
        picture_path,
        scenario,
        seed,
        ..
    } = prepared;
    let mut report: Report = match std::fs::read_to_string(&sim_report) {
        Ok(text) => serde_json::from_str(&text).map_err(|e| {
            anyhow::anyhow!(
                "the simulator's report {} is not a report: {e}",
                sim_report.display()
            )
        })?,
        Err(_) => Report::aborted(&scenario, seed, "the simulator wrote no report"),
    };
    let _ = std::fs::remove_file(&sim_report);
    report.restarts = outcome.restarts;
    report.alerts = outcome.alerts;
    report.chaos = outcome.chaos;
    match outcome.cause {
        StopCause::BaseFinished => {}
        StopCause::Intensity(why) | StopCause::StartFailed(why) | StopCause::BaseFailed(why) => {
            report.outcome = ReportOutcome::Aborted;
            report.reason = why;
        }
        StopCause::StopRequested | StopCause::Signal => {
            report.outcome = ReportOutcome::Aborted;
            report.reason = "the run was stopped before it ended".into();
        }
    }
    if !outcome.observers_failed.is_empty() {
        report.recording = Some(format!(
            "incomplete: {}",
            outcome.observers_failed.join("; ")
        ));
    }
    std::fs::write(&report_path, serde_json::to_string_pretty(&report)? + "\n")
        .map_err(|e| anyhow::anyhow!("cannot write the report {}: {e}", report_path.display()))?;
    crate::say!(
        "outcome: {} — {} (sim {:.1} s, {} bumps, longest standstill {:.1} s)",
        report.outcome,
        report.reason,
        report.sim_time_s,
        report.bumps,
        report.max_standstill_s,
    );
    crate::say!("report: {}", report_path.display());
    crate::say!("picture: {}", picture_path.display());
    for failed in &outcome.observers_failed {
        crate::say!("recording: INCOMPLETE — {failed}");
    }
    let complete = outcome.observers_failed.is_empty();
    Ok(RunResult {
        // The mission's definition of success, as the campaign counts it.
        exit: if report.met_the_mission() && complete {
            0
        } else {
            1
        },
        report,
        report_path,
        picture_path,
    })
}

/// The worker that records a whole run: `pico tap record` started before
/// the base, so that it hears the first tick.
fn recorder(file: &Path, scenario: &Path, instance: &str) -> crate::set::WorkerSpec {
    crate::set::WorkerSpec {
        name: "recorder".into(),
        binary: "pico".into(),
        args: vec![
            "tap".into(),
            "record".into(),
            abs(file).display().to_string(),
            "--scenario".into(),
            abs(scenario).display().to_string(),
            "--instance".into(),
            instance.to_owned(),
            "--hold-lockstep".into(),
        ],
        restart: crate::set::Restart::Temporary,
        base: false,
        heartbeat_timeout_ms: None,
        observer: true,
    }
}

/// The placeholder values a scenario gives: its map, point map and cabinets.
fn scenario_vars(scenario: &Scenario) -> ArgVars {
    let mut vars = ArgVars::default();
    if let Some(m) = &scenario.map_path {
        vars.set("map", vec![abs(m).display().to_string()]);
    }
    if let Some(pm) = &scenario.pointmap {
        vars.set("pointmap", vec![abs(pm).display().to_string()]);
    }
    vars.set(
        "cabinets",
        scenario.cabinets.iter().map(u32::to_string).collect(),
    );
    vars
}

/// What `pico up` starts (its command line).
#[derive(Debug, Clone, clap::Args)]
pub struct UpRequest {
    /// The set (a name in config/sets, or a file).
    pub set: String,
    /// The scenario the base loads (default: the set's).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// The instance.
    #[arg(long, default_value = "default")]
    pub instance: String,
    /// A robot set: the robot's profile, a name in `config/robots` or a
    /// file (default: the set's, `pico`).
    #[arg(long)]
    pub robot: Option<String>,
    /// A robot set: the ROS master (default: `ROS_MASTER_URI`, else the
    /// profile's).
    #[arg(long)]
    pub master: Option<String>,
    /// The map (EMC JSON), in place of the scenario's.
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// The point map, in place of the scenario's; with `--map` and no
    /// point map, one is built from the map.
    #[arg(long)]
    pub pointmap: Option<PathBuf>,
    /// The cabinets to visit, in order, in place of the scenario's.
    #[arg(long, num_args = 1..)]
    pub cabinets: Option<Vec<u32>>,
}

/// `pico up`: starts a set in real time and keeps it up until `pico stop`,
/// Ctrl-C or SIGTERM.
pub fn up(req: &UpRequest, config_dir: &Path, bin_dir: &Path) -> Result<Outcome, anyhow::Error> {
    let instance = req.instance.as_str();
    let set_path = ProcessSet::find(&req.set, config_dir);
    let mut set = ProcessSet::load(&set_path).map_err(BadInput::from)?;
    Instance::new(instance)
        .and_then(|i| i.prepare().map(|()| i))
        .map_err(BadInput::from)?;
    let scenario = req.scenario.clone().or_else(|| set.scenario.clone());
    let mut base_args = Vec::new();
    let mut vars = ArgVars::default();
    let (mut map, mut seed) = (None, None);
    let out_dir = abs(Path::new("out")).join(instance);
    let mut loaded_map = None;
    if let Some(s) = &scenario {
        let loaded = Scenario::load(s, None).map_err(BadInput::from)?;
        vars = scenario_vars(&loaded);
        map = loaded.map_path.as_deref().map(abs);
        seed = Some(loaded.seed);
        loaded_map = Some(loaded.map.clone());
        if !set.robot {
            base_args = vec!["--scenario".to_owned(), abs(s).display().to_string()];
        }
    }
    vars.set("out-dir", vec![out_dir.display().to_string()]);
    if let Some(m) = &req.map {
        let loaded = pico_world::Map::load(m).map_err(BadInput::from)?;
        vars.set("map", vec![abs(m).display().to_string()]);
        map = Some(abs(m));
        let loaded = &*loaded_map.insert(loaded);
        if req.pointmap.is_none() {
            let built = pico_world::pointmap::build(loaded)
                .map_err(|e| BadInput::Other(format!("{}: no point map: {e}", m.display())))?;
            let file = out_dir.join("pointmap.json");
            write_built_pointmap(&built, &file, "built by pico up from the map")?;
            vars.set("pointmap", vec![file.display().to_string()]);
        }
    }
    if let Some(pm) = &req.pointmap {
        pico_world::PointMap::load(pm, loaded_map.as_ref()).map_err(BadInput::from)?;
        vars.set("pointmap", vec![abs(pm).display().to_string()]);
    }
    if let Some(c) = &req.cabinets {
        vars.set("cabinets", c.iter().map(u32::to_string).collect());
    }
    vars.set("config-dir", vec![abs(config_dir).display().to_string()]);
    set.expand(&vars).map_err(BadInput::Other)?;
    if set.robot {
        if let Some(r) = &req.robot {
            let profile = crate::set::config_file(r, config_dir, "robots");
            if !profile.exists() {
                return Err(BadInput::Other(format!(
                    "--robot {r}: no robot profile {}",
                    profile.display()
                ))
                .into());
            }
            set.set_base_option("--robot", &abs(&profile).display().to_string())
                .map_err(BadInput::Other)?;
        }
        if let Some(m) = &req.master {
            set.set_base_option("--master", m)
                .map_err(BadInput::Other)?;
        }
    } else if req.robot.is_some() || req.master.is_some() {
        return Err(BadInput::Other(format!(
            "--robot and --master are for a robot set; `{}` runs the simulator",
            set.name
        ))
        .into());
    }
    if scenario.is_none() && !set.robot && set.workers.iter().any(|w| w.base) {
        return Err(BadInput::Other(format!(
            "set `{}` has a base but no scenario: pass --scenario",
            set.name
        ))
        .into());
    }
    let about = crate::about::About {
        set: set.name.clone(),
        scenario: scenario.as_deref().filter(|_| !set.robot).map(abs),
        map,
        seed,
    };
    let launch = Launch {
        set,
        instance: instance.to_owned(),
        clock: ClockMode::Realtime,
        bin_dir: bin_dir.to_owned(),
        base_args,
        print_mission: true,
        worker_log: None,
        swap_at: None,
        chaos: None,
        about,
        watch_standstill: true,
        spin_us: 0,
    };
    crate::supervise::preflight(&launch).map_err(BadInput::Other)?;
    Ok(supervise(&launch)?)
}

/// Writes a point map built from a map to `file` (its folder made first),
/// for the planner and the mission to read.
fn write_built_pointmap(
    pm: &pico_world::PointMap,
    file: &Path,
    comment: &str,
) -> Result<(), anyhow::Error> {
    if let Some(dir) = file.parent() {
        std::fs::create_dir_all(dir)
            .map_err(|e| BadInput::Other(format!("cannot create {}: {e}", dir.display())))?;
    }
    let text = serde_json::to_string_pretty(&pm.to_json(comment))?;
    std::fs::write(file, text + "\n")
        .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", file.display()))?;
    Ok(())
}

/// `pico pointmap MAP [--out FILE]`: builds the point map of `map`
/// ([`pico_world::pointmap::build`]) and prints it, or writes it to `out`
/// (never over an existing file).
pub fn pointmap(map: &Path, out: Option<&Path>) -> Result<(), anyhow::Error> {
    let m = pico_world::Map::load(map).map_err(BadInput::from)?;
    let pm = pico_world::pointmap::build(&m)
        .map_err(|e| BadInput::Other(format!("{}: no point map: {e}", map.display())))?;
    let comment = format!(
        "built by `pico pointmap` from {}: {} points, cabinets 0-{} at their points",
        map.file_name().map_or_else(
            || map.display().to_string(),
            |n| n.to_string_lossy().into_owned()
        ),
        pm.points.len(),
        m.cabinets.len().saturating_sub(1)
    );
    let text = serde_json::to_string_pretty(&pm.to_json(&comment))? + "\n";
    match out {
        None => crate::say_raw!("{text}"),
        Some(file) => {
            // A new file only: never over one, never through a link (a
            // dangling one included: O_EXCL does not follow it).
            let created = std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(file);
            let mut f = match created {
                Ok(f) => f,
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    return Err(BadInput::Other(format!(
                        "--out {}: a file or a link is there; pico pointmap never overwrites a file nor writes through a link",
                        file.display()
                    ))
                    .into());
                }
                Err(e) => return Err(anyhow::anyhow!("cannot write {}: {e}", file.display())),
            };
            if let Err(e) = std::io::Write::write_all(&mut f, text.as_bytes()) {
                let _ = std::fs::remove_file(file);
                return Err(anyhow::anyhow!("cannot write {}: {e}", file.display()));
            }
            crate::say!("point map: {} ({} points)", file.display(), pm.points.len());
        }
    }
    Ok(())
}
