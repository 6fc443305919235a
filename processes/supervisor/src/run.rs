//! `pico run` (one challenge in lockstep, to its end) and `pico up` (a set in
//! real time until stopped).

pub use crate::launch::{BadInput, abs};
use crate::launch::{LaunchBuilder, preflight, write_built_pointmap};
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
    let mut scenario =
        Scenario::load_with_pointmap(&req.scenario, req.seed, req.pointmap.as_deref())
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
    let mut builder = LaunchBuilder::new(&set_name, &req.config_dir)?;
    if let Some(why) = builder.set().lockstep_refusal() {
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
    builder.base_args(base_args);
    builder.scenario(&req.scenario, &scenario);
    let cabinets = req
        .cabinets
        .clone()
        .unwrap_or_else(|| scenario.cabinets.clone());
    builder.cabinets(&cabinets);
    builder.file("out-dir", report_path.parent().unwrap_or(Path::new(".")));
    if let Some(v) = &req.localiser {
        builder.localiser(v)?;
    }
    if let Some(file) = &req.record {
        builder.record(file, &req.scenario, &instance_name)?;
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
        builder.set().name,
        instance_name,
        if scenario.challenge == Challenge::Hospital {
            format!(", cabinets {cabinets:?}")
        } else {
            String::new()
        }
    );
    let clock = if req.realtime {
        ClockMode::Realtime
    } else {
        ClockMode::Lockstep
    };
    let launch = Launch {
        worker_log: Some("warn".into()),
        swap_at: req.swap_at.clone(),
        chaos,
        spin_us: if req.realtime {
            0
        } else {
            req.spin_us.unwrap_or_else(default_spin_us)
        },
        ..builder.build(&instance_name, clock, &req.bin_dir)?
    };
    preflight(&launch)?;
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
    report.swap_attempts = outcome.swap_attempts;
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
    let mut builder = LaunchBuilder::new(&req.set, config_dir)?;
    Instance::new(instance)
        .and_then(|i| i.prepare().map(|()| i))
        .map_err(BadInput::from)?;
    let robot = builder.set().robot;
    let scenario = req
        .scenario
        .clone()
        .or_else(|| builder.set().scenario.clone());
    let out_dir = abs(Path::new("out")).join(instance);
    let mut loaded_map = None;
    if let Some(s) = &scenario {
        let loaded = Scenario::load(s, None).map_err(BadInput::from)?;
        builder.scenario(s, &loaded);
        loaded_map = Some(loaded.map);
        if robot {
            // A robot set's scenario gives only the map: the robot runs none.
            builder.about_mut().scenario = None;
        } else {
            builder.base_args(["--scenario".to_owned(), abs(s).display().to_string()]);
        }
    }
    builder.file("out-dir", &out_dir);
    if let Some(m) = &req.map {
        let loaded = pico_world::Map::load(m).map_err(BadInput::from)?;
        builder.file("map", m);
        builder.about_mut().map = Some(abs(m));
        let loaded = &*loaded_map.insert(loaded);
        if req.pointmap.is_none() {
            let built = pico_world::pointmap::build(loaded)
                .map_err(|e| BadInput::Other(format!("{}: no point map: {e}", m.display())))?;
            let file = out_dir.join("pointmap.json");
            write_built_pointmap(&built, &file, "built by pico up from the map")?;
            builder.file("pointmap", &file);
        }
    }
    if let Some(pm) = &req.pointmap {
        pico_world::PointMap::load(pm, loaded_map.as_ref()).map_err(BadInput::from)?;
        builder.file("pointmap", pm);
    }
    if let Some(c) = &req.cabinets {
        builder.cabinets(c);
    }
    robot_options(&mut builder, req, config_dir)?;
    let set = builder.set();
    if scenario.is_none() && !robot && set.workers.iter().any(|w| w.base) {
        return Err(BadInput::Other(format!(
            "set `{}` has a base but no scenario: pass --scenario",
            set.name
        ))
        .into());
    }
    let launch = builder.build(instance, ClockMode::Realtime, bin_dir)?;
    preflight(&launch)?;
    Ok(supervise(&launch)?)
}

/// `--robot` and `--master`, for a robot set's bridge only.
fn robot_options(
    builder: &mut LaunchBuilder,
    req: &UpRequest,
    config_dir: &Path,
) -> Result<(), BadInput> {
    let set = builder.set_mut();
    if !set.robot {
        if req.robot.is_some() || req.master.is_some() {
            return Err(BadInput::Other(format!(
                "--robot and --master are for a robot set; `{}` runs the simulator",
                set.name
            )));
        }
        return Ok(());
    }
    if let Some(r) = &req.robot {
        let profile = crate::set::config_file(r, config_dir, "robots");
        if !profile.exists() {
            return Err(BadInput::Other(format!(
                "--robot {r}: no robot profile {}",
                profile.display()
            )));
        }
        set.set_base_option("--robot", &abs(&profile).display().to_string())
            .map_err(BadInput::Other)?;
    }
    if let Some(m) = &req.master {
        set.set_base_option("--master", m)
            .map_err(BadInput::Other)?;
    }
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
