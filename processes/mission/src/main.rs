//! `pico-mission`: the state charts (see the crate docs).
use clap::Parser;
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
    config: Option<std::path::PathBuf>,
    /// Overrides the escape strategy of the config.
    #[arg(long, value_enum)]
    strategy: Option<StrategyArg>,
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
}

/// `config/mission.toml`.
#[derive(Debug, Default, serde::Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
struct MissionConfig {
    #[serde(default)]
    escape: pico_mission::escape::EscapeConfig,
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
            ChartArg::Escape => pico_mission::io::run_escape(&cli.node, &cfg.escape),
        }
    })
}
