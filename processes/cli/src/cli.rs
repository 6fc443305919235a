//! Command line of `pico`.

use std::path::PathBuf;

/// pico: the PICO robot's software as a shared-memory multi-process runtime.
#[derive(Debug, clap::Parser)]
#[command(name = "pico", version)]
pub struct Cli {
    /// Where `config/` is (default: `./config`, else beside the binary's workspace).
    #[arg(long, global = true, env = "PICO_CONFIG_DIR")]
    pub config_dir: Option<PathBuf>,
    /// Subcommand.
    #[command(subcommand)]
    pub command: Cmd,
}

/// The subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum Cmd {
    /// Run one challenge to its end (lockstep by default) and print the outcome.
    Run {
        /// The scenario file.
        scenario: PathBuf,
        /// Cabinets to visit, in order (hospital).
        #[arg(long, num_args = 1..)]
        cabinets: Option<Vec<u32>>,
        /// Seed for everything the scenario marks random.
        #[arg(long)]
        seed: Option<u64>,
        /// Run in real time (30 Hz) instead of lockstep.
        #[arg(long)]
        realtime: bool,
        /// Lockstep only: each stage and the simulator poll for their next
        /// input for up to US microseconds, yielding the CPU between polls,
        /// before they block; 0 blocks at once. Default: 3000 on a machine
        /// with more than one CPU (a lockstep ring is a chain, so one run
        /// leaves a CPU free), else 0. Faster for one run; slower when runs
        /// share the cores, so `pico campaign` never spins (see
        /// BENCHMARKS.md). Reports are the same either way.
        #[arg(long, value_name = "US", conflicts_with = "realtime")]
        #[arg(value_parser = clap::value_parser!(u64).range(0..=pico_harness::MAX_SPIN_US))]
        spin_us: Option<u64>,
        /// Where to write the report JSON.
        #[arg(long)]
        report: Option<PathBuf>,
        /// Where to write the SVG picture.
        #[arg(long)]
        picture: Option<PathBuf>,
        /// Where to write the ground-truth trace (JSON lines).
        #[arg(long)]
        trace: Option<PathBuf>,
        /// The instance to run in (default: a fresh one).
        #[arg(long)]
        instance: Option<String>,
        /// The process set (default: the scenario's challenge).
        #[arg(long)]
        set: Option<String>,
        /// The localiser variant to start with (default: the set's).
        #[arg(long)]
        localiser: Option<String>,
        /// Hot-swap the localiser to VARIANT when the run reaches TICK
        /// (`TICK=VARIANT`), as `pico swap` would.
        #[arg(long, value_parser = parse_swap_at)]
        swap_at: Option<(u64, String)>,
        /// Inject faults at sim-time intervals: `kill:every=20s` (SIGKILL a
        /// random worker), `hang:every=…` (SIGSTOP one), `swap:every=…` (hot
        /// swaps); comma-separated.
        #[arg(long)]
        chaos: Option<String>,
        /// Record every service from the first tick into FILE (`pico tap
        /// record` started before the base); replay it with `pico tap replay`.
        #[arg(long, value_name = "FILE")]
        record: Option<PathBuf>,
        /// The point map to plan on, in place of the scenario's (e.g. one
        /// `pico pointmap` built).
        #[arg(long, value_name = "FILE")]
        pointmap: Option<PathBuf>,
        /// Check every input (scenario, map, point map, set, each worker's
        /// configuration) and exit: 0 when all are valid, 2 when not.
        #[arg(long)]
        check: bool,
    },
    /// Many runs of a scenario with different seeds, in parallel instances;
    /// one JSON line per run, a summary table at the end. With `--slurm`, the
    /// same campaign as a Slurm array job (`status`, `resume` and `merge`
    /// follow it).
    Campaign(CampaignArgs),
    /// Build a point map for an EMC map: a point in front of every cabinet,
    /// one each side of every doorway, points through the rooms and
    /// hallways, straight paths where PICO's footprint clears the walls.
    Pointmap {
        /// The map (JSON).
        map: PathBuf,
        /// Write it here (never over an existing file) instead of printing it.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Start a process set in real time and keep it up until `pico stop`.
    Up(pico_supervisor::run::UpRequest),
    /// The shortest route on a point map (the planner's algorithm, offline).
    Plan {
        /// The point map (JSON).
        pointmap: PathBuf,
        /// Start point id.
        from: usize,
        /// Goal point id.
        to: usize,
        /// Paths to treat as blocked, as `A-B`.
        #[arg(long, num_args = 1..)]
        block: Vec<String>,
        /// The map that places cabinet points (default: `NAME.json` beside `NAME.points.json`).
        #[arg(long)]
        map: Option<PathBuf>,
    },
    /// Compare run reports key by key, less what the wall clock decides
    /// (`Report::without_wall_clock`): two report files, or two folders
    /// (every report of the first beside the one of the same name in the
    /// second; the built point maps, `*.pointmap.json`, left out). A key
    /// only one report has (one written before it was added) is the same
    /// when empty there. Exit 0 when all are equal, 1 when not (the
    /// differing keys named), 2 for a file that is not a report.
    Compare {
        /// The first report, or folder of reports.
        old: PathBuf,
        /// The second.
        new: PathBuf,
    },
    /// Watch a running set (list, echo, hz, view), record it, and replay
    /// recordings.
    Tap {
        /// What to do.
        #[command(subcommand)]
        what: TapCmd,
        /// The instance to watch or record (default: the only one running);
        /// for replay, the fresh one to create (default `replay-<pid>`).
        #[arg(long, global = true)]
        instance: Option<String>,
    },
    /// Stop a running set.
    Stop {
        /// The instance (default: the only one running).
        #[arg(long)]
        instance: Option<String>,
    },
    /// A table of the running set's workers.
    Status {
        /// The instance (default: the only one running).
        #[arg(long)]
        instance: Option<String>,
        /// One JSON object: `set`, `instance`, `workers` (each `name`, `pid`,
        /// `state`, `restarts`, `heartbeat_age_ms`, `last_tick`,
        /// `published`, `rate_hz`), `localiser` (`variant`, `generation`,
        /// `status`) and `swapping`.
        #[arg(long)]
        json: bool,
    },
    /// Hot-swap the localiser of a running set to another variant (or a
    /// freshly built binary of the same one) while PICO drives.
    Swap {
        /// The worker (`localiser`).
        worker: String,
        /// The variant: odometry, corners or particles.
        variant: String,
        /// The instance (default: the only one running).
        #[arg(long)]
        instance: Option<String>,
    },
    /// Restart one worker of a running set.
    Restart {
        /// The worker.
        name: String,
        /// The instance (default: the only one running).
        #[arg(long)]
        instance: Option<String>,
    },
}

/// `pico tap` subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum TapCmd {
    /// Every service of the contract with its sample type, publishers,
    /// subscribers and rate over one second.
    List,
    /// Print samples of the given services (all when none), readably or as JSON lines.
    Echo {
        /// Services, e.g. `mission/state`.
        services: Vec<String>,
        /// Stop after this many samples.
        #[arg(long)]
        count: Option<u64>,
        /// One JSON object per line: {"service", "sample"}.
        #[arg(long)]
        json: bool,
    },
    /// Rates, mean, smallest and largest interval, and the age of the last
    /// sample, updated every second.
    Hz {
        /// Services (all when none).
        services: Vec<String>,
        /// Stop after this many updates (default: until Ctrl-C).
        #[arg(long, default_value_t = 0)]
        rounds: u32,
    },
    /// Record every sample of the given services (all when none), with its
    /// arrival time, into FILE until Ctrl-C, `--seconds` or the set's end.
    Record {
        /// The recording to write (an existing file is never overwritten).
        file: PathBuf,
        /// Services (all when none).
        services: Vec<String>,
        /// Stop after this many seconds.
        #[arg(long)]
        seconds: Option<f64>,
        /// The scenario the set runs, noted in the recording for replay.
        #[arg(long)]
        scenario: Option<PathBuf>,
        /// Tell a lockstep simulator started with `--await-recorder` how far
        /// the recording has got, so that it never runs ahead of it (what
        /// `pico run --record` does).
        #[arg(long)]
        hold_lockstep: bool,
    },
    /// The services, sample counts, ticks and duration of a recording, every
    /// record checked.
    Info {
        /// The recording.
        file: PathBuf,
    },
    /// Write a recording as MCAP, with Foxglove's schemas (scans, poses,
    /// transforms, the map, features, route and mission log), for Foxglove,
    /// Lichtblick or any MCAP reader. The recording is checked first.
    Export {
        /// The recording (`.picorec`).
        file: PathBuf,
        /// The MCAP file to write (an existing file is never overwritten).
        #[arg(long, value_name = "OUT.mcap")]
        mcap: PathBuf,
    },
    /// Serve a running set live to Foxglove or Lichtblick over the Foxglove
    /// WebSocket protocol (ws://BIND:PORT), until Ctrl-C or the set's end.
    Foxglove {
        /// The port (0: any free one; the one taken is printed).
        #[arg(long, default_value_t = 8765)]
        port: u16,
        /// The address to serve on; another than 127.0.0.1 lets other machines see the robot.
        #[arg(long, default_value = "127.0.0.1")]
        bind: String,
        /// A web page origin allowed to connect besides loopback pages
        /// (repeatable: `--allow-origin https://app.foxglove.dev`); other
        /// pages' connections are refused with 403.
        #[arg(long, value_name = "ORIGIN")]
        allow_origin: Vec<String>,
    },
    /// Replay a recording through perception, detection and the localiser in
    /// a fresh instance and compare their outputs with the recorded ones
    /// (exit 0 when equal, 1 when not).
    Replay {
        /// The recording.
        file: PathBuf,
        /// Real time at this multiple of the robot's recorded pace (default: lockstep).
        #[arg(long)]
        #[arg(value_parser = parse_speed)]
        speed: Option<f64>,
        /// The process set (default `replay`).
        #[arg(long)]
        set: Option<String>,
        /// The localiser variant (default: the one the recording used).
        #[arg(long)]
        localiser: Option<String>,
        /// The map (default: the recorded scenario's).
        #[arg(long)]
        map: Option<PathBuf>,
        /// Where to write the comparison (default `out/replay/<name>.json`).
        #[arg(long)]
        report: Option<PathBuf>,
    },
    /// A live terminal view: the map, laser points, detected walls and
    /// corners, the pose (and the true one), the target, the route and the
    /// mission's state. Keys: +/- zoom, arrows pan, f follow, space pause, q quit.
    View {
        /// The map to draw (default: the running scenario's).
        #[arg(long)]
        map: Option<PathBuf>,
    },
    /// The ring of a process set: who writes each service, who reads it and
    /// how (from `pico_ipc_types::ring`), checked (one publisher per service,
    /// every input fed, no cycle without a backward edge, `sim/truth` for
    /// the base only). Text, or Graphviz DOT with `--dot`.
    Graph {
        /// The set (a name in `config/sets/` or a path).
        #[arg(long, default_value = "hospital")]
        set: String,
        /// Print Graphviz DOT (`| dot -Tsvg`): gating edges solid, backward
        /// edges dashed, the others dotted.
        #[arg(long)]
        dot: bool,
    },
    /// The base of a replay (started by `pico tap replay`).
    #[command(hide = true)]
    Play {
        /// The recording.
        file: PathBuf,
        /// Services the set publishes: compared, not replayed.
        #[arg(long, value_delimiter = ',')]
        live: Vec<String>,
        /// Lockstep: the service whose answer to a tick releases the next,
        /// with those the recording holds samples of.
        #[arg(long = "await", default_value = "world/pose")]
        await_service: String,
        /// Real time at this multiple of the recorded pace.
        #[arg(long)]
        #[arg(value_parser = parse_speed)]
        speed: Option<f64>,
        /// Where to write the comparison.
        #[arg(long)]
        report: PathBuf,
    },
}

fn parse_swap_at(s: &str) -> Result<(u64, String), String> {
    let (tick, variant) = s
        .split_once('=')
        .ok_or_else(|| format!("`{s}`: expected TICK=VARIANT"))?;
    let tick = tick
        .parse()
        .map_err(|e| format!("`{tick}`: {e}; expected a tick number"))?;
    pico_ipc_types::LocaliserVariant::parse(variant)
        .map_err(|e| format!("`{s}`: unknown variant `{variant}`: {e}"))?;
    Ok((tick, variant.to_owned()))
}

/// A replay's pace: 0.01 to 1000 times the recorded one.
fn parse_speed(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .parse()
        .map_err(|e| format!("`{s}`: {e}; expected a number"))?;
    if v.is_finite() && (0.01..=1000.0).contains(&v) {
        Ok(v)
    } else {
        Err(format!(
            "`{s}`: expected 0.01 to 1000 times the recorded pace"
        ))
    }
}

/// Runs at a time: 1 to 256.
fn parse_jobs(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if (1..=256).contains(&n) => Ok(n),
        _ => Err(format!("`{s}`: expected 1 to 256 runs at a time")),
    }
}

fn parse_shard(s: &str) -> Result<(u64, u64), String> {
    let (i, k) = s
        .split_once('/')
        .ok_or_else(|| format!("`{s}`: expected I/K, e.g. 1/4"))?;
    let (i, k): (u64, u64) = (
        i.parse().map_err(|e| format!("`{i}`: {e}"))?,
        k.parse().map_err(|e| format!("`{k}`: {e}"))?,
    );
    if k == 0 || i == 0 || i > k {
        return Err(format!("`{s}`: expected 1 <= I <= K"));
    }
    Ok((i, k))
}

/// `pico campaign`: run one, or follow one submitted to Slurm.
#[derive(Debug, clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct CampaignArgs {
    /// Follow a campaign submitted with `--slurm`.
    #[command(subcommand)]
    pub on: Option<CampaignCmd>,
    /// The scenario file.
    #[arg(required = true)]
    pub scenario: Option<PathBuf>,
    /// How many runs.
    #[arg(long, default_value_t = 100)]
    #[arg(value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    pub runs: u64,
    /// Runs at a time (default: the number of cores).
    #[arg(long)]
    #[arg(value_parser = parse_jobs)]
    pub jobs: Option<usize>,
    /// The first seed (runs use seed, seed + 1, …).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The results file (default `out/campaign/<scenario>.jsonl`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Finish an interrupted campaign: skip the seeds the results file has.
    #[arg(long, conflicts_with = "slurm")]
    pub resume: bool,
    /// Only the I-th of K deterministic slices (`I/K`), to spread a campaign over machines.
    #[arg(long, value_parser = parse_shard, conflicts_with = "slurm")]
    pub shard: Option<(u64, u64)>,
    /// Faults to inject in every run (see `pico run --chaos`).
    #[arg(long)]
    pub chaos: Option<String>,
    /// The localiser variant.
    #[arg(long)]
    pub localiser: Option<String>,
    /// The process set.
    #[arg(long)]
    pub set: Option<String>,
    /// The point map, in place of the scenario's (see `pico run --pointmap`).
    #[arg(long, value_name = "FILE")]
    pub pointmap: Option<PathBuf>,
    /// Submit the campaign to Slurm as an array job (its folder: `<out>.slurm/`).
    #[arg(long)]
    pub slurm: bool,
    /// Slurm: tasks in the array (default: one per 200 runs).
    #[arg(long, requires = "slurm")]
    #[arg(value_parser = clap::value_parser!(u64).range(1..=100_000))]
    pub tasks: Option<u64>,
    /// Slurm: the partition.
    #[arg(long, requires = "slurm")]
    pub partition: Option<String>,
    /// Slurm: each task's time limit (`MM`, `HH:MM:SS`, `D-HH`, …).
    #[arg(long, requires = "slurm")]
    pub time: Option<String>,
    /// Slurm: CPUs per task; each task runs that many runs at a time.
    #[arg(long, requires = "slurm", default_value_t = 1)]
    #[arg(value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub cpus_per_task: u32,
    /// Slurm: the account to charge.
    #[arg(long, requires = "slurm")]
    pub account: Option<String>,
    /// Slurm: one more `sbatch` option, as given (repeatable: `--slurm-opt=--qos=low`).
    #[arg(long, requires = "slurm", allow_hyphen_values = true)]
    pub slurm_opt: Vec<String>,
    /// Slurm: copy the binaries, the configuration and the inputs into DIR
    /// (a folder every node sees) and run them from there.
    #[arg(long, value_name = "DIR", requires = "slurm")]
    pub stage: Option<PathBuf>,
    /// Slurm: wait for the tasks, then merge into `--out` and print the
    /// summary, as a local campaign does.
    #[arg(long, requires = "slurm")]
    pub wait: bool,
}

/// What to do with a campaign submitted to Slurm.
#[derive(Debug, clap::Subcommand)]
pub enum CampaignCmd {
    /// Progress, each task's Slurm state and the summary so far.
    Status {
        /// The campaign's folder (`<out>.slurm`).
        folder: PathBuf,
        /// Keep watching until no task is queued or running.
        #[arg(long)]
        wait: bool,
    },
    /// Resubmit the tasks whose seeds are not all done; each runs only its
    /// missing seeds.
    Resume {
        /// The campaign's folder.
        folder: PathBuf,
        /// Wait for them, then merge into the campaign's results file.
        #[arg(long)]
        wait: bool,
    },
    /// Write the campaign's one results file from its shards and print the
    /// summary.
    Merge {
        /// The campaign's folder.
        folder: PathBuf,
        /// Where (default: the `--out` it was submitted with).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}
