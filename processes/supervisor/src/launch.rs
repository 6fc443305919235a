//! From a request to a [`Launch`]: the steps `pico run` (and so every run of
//! a campaign, which is a `pico run`), `pico up` and `pico tap replay` share.
//! The set is found and loaded (its graph checked), its `{placeholders}`
//! filled from the scenario, the output folder and the config folder, the
//! localiser's variant chosen, and the base given its arguments.

use crate::about::About;
use crate::set::{ArgVars, ProcessSet, Restart, WorkerSpec};
use crate::supervise::Launch;
use pico_harness::ClockMode;
use pico_ipc_types::topics::roles;
use pico_world::Scenario;
use std::path::{Path, PathBuf};

/// Why `pico run`, `pico up` or a replay could not even start (exit status 2).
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

/// `p` made absolute (as it is when that fails).
pub fn abs(p: &Path) -> PathBuf {
    std::path::absolute(p).unwrap_or_else(|_| p.to_owned())
}

/// A launch being put together.
#[derive(Debug)]
pub struct LaunchBuilder {
    set: ProcessSet,
    vars: ArgVars,
    base_args: Vec<String>,
    localiser: Option<String>,
    about: About,
}

impl LaunchBuilder {
    /// The set `name` (a name in `config_dir/sets`, or a file), loaded and
    /// its graph checked; `{config-dir}` is `config_dir`.
    pub fn new(name: &str, config_dir: &Path) -> Result<Self, BadInput> {
        let path = ProcessSet::find(name, config_dir);
        if !path.exists() {
            return Err(BadInput::Other(format!(
                "no process set `{name}`: {} does not exist",
                path.display()
            )));
        }
        let set = ProcessSet::load(&path)?;
        let mut vars = ArgVars::default();
        vars.set("config-dir", vec![abs(config_dir).display().to_string()]);
        Ok(Self {
            about: About {
                set: set.name.clone(),
                ..About::default()
            },
            set,
            vars,
            base_args: Vec::new(),
            localiser: None,
        })
    }

    /// The set as loaded.
    pub fn set(&self) -> &ProcessSet {
        &self.set
    }

    /// The set, for a change the builder does not make itself.
    pub fn set_mut(&mut self) -> &mut ProcessSet {
        &mut self.set
    }

    /// The scenario (in `file`) the set runs: its map, point map and
    /// cabinets fill the placeholders, and taps are told of it.
    pub fn scenario(&mut self, file: &Path, scenario: &Scenario) {
        if let Some(m) = &scenario.map_path {
            self.vars.set("map", vec![abs(m).display().to_string()]);
        }
        if let Some(pm) = &scenario.pointmap {
            self.vars
                .set("pointmap", vec![abs(pm).display().to_string()]);
        }
        self.vars.set(
            "cabinets",
            scenario.cabinets.iter().map(u32::to_string).collect(),
        );
        self.about.scenario = Some(abs(file));
        self.about.map = scenario.map_path.as_deref().map(abs);
        self.about.seed = Some(scenario.seed);
    }

    /// Sets placeholder `{name}` (a file, made absolute).
    pub fn file(&mut self, name: &'static str, file: &Path) {
        self.vars.set(name, vec![abs(file).display().to_string()]);
    }

    /// Sets placeholder `{cabinets}`.
    pub fn cabinets(&mut self, cabinets: &[u32]) {
        self.vars
            .set("cabinets", cabinets.iter().map(u32::to_string).collect());
    }

    /// What taps will be told of the set.
    pub fn about_mut(&mut self) -> &mut About {
        &mut self.about
    }

    /// Arguments for the base.
    pub fn base_args<I: IntoIterator<Item = String>>(&mut self, args: I) {
        self.base_args.extend(args);
    }

    /// Starts the localiser as `variant` (one of
    /// [`pico_ipc_types::LOCALISER_VARIANTS`]) instead of the set's own.
    pub fn localiser(&mut self, variant: &str) -> Result<(), BadInput> {
        pico_ipc_types::LocaliserVariant::parse(variant)
            .map_err(|e| BadInput::Other(format!("--localiser {variant}: {e}")))?;
        if !self.set.has(roles::LOCALISER) {
            return Err(BadInput::Other(format!(
                "--localiser {variant}: set `{}` has no localiser",
                self.set.name
            )));
        }
        self.localiser = Some(variant.to_owned());
        Ok(())
    }

    /// Records every service into `file` from the first tick: `pico tap
    /// record` started first, which a lockstep simulator never runs ahead
    /// of. A recording never overwrites a file.
    pub fn record(&mut self, file: &Path, scenario: &Path, instance: &str) -> Result<(), BadInput> {
        if file.exists() {
            return Err(BadInput::Other(format!(
                "--record {}: the file exists; a recording never overwrites one",
                file.display()
            )));
        }
        let recorder = WorkerSpec {
            name: "recorder".into(),
            binary: "pico".into(),
            runs: None,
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
            restart: Restart::Temporary,
            base: false,
            heartbeat_timeout_ms: None,
            observer: true,
        };
        self.set.workers.insert(0, recorder);
        self.base_args.push("--await-recorder".into());
        Ok(())
    }

    /// The launch of the set in `instance`, its arguments final, with
    /// the defaults of a set that runs the mission (what it says printed,
    /// the no-stall rule watched, no spin, no swap, no chaos). A
    /// placeholder without a value is an error naming the worker.
    pub fn build(
        mut self,
        instance: &str,
        clock: ClockMode,
        bin_dir: &Path,
    ) -> Result<Launch, BadInput> {
        self.set.expand(&self.vars).map_err(BadInput::Other)?;
        if let Some(v) = &self.localiser {
            self.set.set_localiser(v).map_err(BadInput::Other)?;
        }
        Ok(Launch {
            set: self.set,
            instance: instance.to_owned(),
            clock,
            bin_dir: bin_dir.to_owned(),
            base_args: self.base_args,
            print_mission: true,
            worker_log: None,
            swap_at: None,
            chaos: None,
            about: self.about,
            watch_standstill: true,
            spin_us: 0,
        })
    }
}

/// Starts each worker of `launch` with `--check` (see
/// [`crate::supervise::preflight`]): a refusal is bad input.
pub fn preflight(launch: &Launch) -> Result<(), BadInput> {
    crate::supervise::preflight(launch).map_err(BadInput::Other)
}

/// Writes a point map built from a map to `file` (its folder made first),
/// for the planner and the mission to read.
pub fn write_built_pointmap(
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
