//! `pico-mission`: the state charts (see the crate docs).
use clap::Parser;
use pico_harness::ProcessError;
use pico_harness::config::{Bounded, Range, within};
use std::path::PathBuf;
use std::process::ExitCode;

/// The mission: decides what PICO does and says so.
#[derive(Debug, clap::Parser)]
#[command(name = "pico-mission", version)]
struct Cli {
    #[command(flatten)]
    node: pico_harness::NodeArgs,
    /// The challenge's chart.
    #[arg(long, value_enum, default_value = "escape")]
    chart: ChartArg,
    /// Parameters (TOML; see config/README.md). Defaults when omitted.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Overrides the escape strategy of the config.
    #[arg(long, value_enum)]
    strategy: Option<StrategyArg>,
    /// Hospital: the map (EMC JSON).
    #[arg(long)]
    map: Option<PathBuf>,
    /// Hospital: the point map (JSON).
    #[arg(long)]
    pointmap: Option<PathBuf>,
    /// Hospital: the cabinets to visit, in order.
    #[arg(long, num_args = 1..)]
    cabinets: Vec<u32>,
    /// Hospital: cabinets already announced (a restarted mission goes on from
    /// there; the supervisor passes them).
    #[arg(long, num_args = 1..)]
    visited: Vec<u32>,
    /// Hospital: where the snapshots at the cabinets are saved.
    #[arg(long)]
    out_dir: Option<PathBuf>,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum StrategyArg {
    /// Find the exit from the doorway gaps; wall-follow if none.
    FindExit,
    /// The seed's wall follower only.
    WallFollower,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum ChartArg {
    /// The escape room.
    Escape,
    /// The hospital.
    Hospital,
}

/// `config/mission.toml`.
#[derive(Debug, Default, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
struct MissionConfig {
    #[serde(default)]
    escape: pico_mission::escape::EscapeConfig,
    #[serde(default)]
    hospital: pico_mission::hospital::HospitalConfig,
}

impl Bounded for MissionConfig {
    fn ranges() -> Vec<Range> {
        let mut r = within("escape", pico_mission::escape::EscapeConfig::ranges());
        r.extend(within(
            "hospital",
            pico_mission::hospital::HospitalConfig::ranges(),
        ));
        r
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    pico_harness::process_main(cli.config.as_deref(), |mut cfg: MissionConfig| {
        if let Some(s) = cli.strategy {
            cfg.escape.strategy = match s {
                StrategyArg::FindExit => pico_mission::escape::Strategy::FindExit,
                StrategyArg::WallFollower => pico_mission::escape::Strategy::WallFollower,
            };
        }
        match cli.chart {
            ChartArg::Escape => pico_mission::io::run_escape(&cli.node, &cfg.escape)?,
            ChartArg::Hospital => hospital(&cli, cfg.hospital)?,
        }
        Ok::<_, ProcessError>(())
    })
}

fn hospital(cli: &Cli, cfg: pico_mission::hospital::HospitalConfig) -> Result<(), ProcessError> {
    let bad = |e: String| ProcessError::BadInput(e);
    let need = |p: &Option<PathBuf>, what: &str| {
        p.clone()
            .ok_or_else(|| bad(format!("--chart hospital needs --{what} FILE")))
    };
    let map_path = need(&cli.map, "map")?;
    let map = pico_world::Map::load(&map_path).map_err(|e| bad(e.to_string()))?;
    let pm = pico_world::PointMap::load(&need(&cli.pointmap, "pointmap")?, Some(&map))
        .map_err(|e| bad(e.to_string()))?;
    let mut mission = pico_mission::hospital::HospitalMission::new(cfg, &map, &pm, &cli.cabinets)
        .map_err(|e| bad(format!("--cabinets: {e}")))?;
    if !cli.visited.is_empty() {
        tracing::info!(visited = ?cli.visited, "going on after a restart");
        mission.skip_visited(&cli.visited);
    }
    let setup = pico_mission::io::HospitalSetup {
        map,
        out_dir: cli.out_dir.clone(),
    };
    pico_mission::io::run_hospital(&cli.node, mission, &setup)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_number_has_a_range() {
        let gaps = pico_harness::config::range_gaps::<super::MissionConfig>();
        assert!(gaps.is_empty(), "{gaps:#?}");
    }
}
