//! `pico-localiser`: publishes PICO's pose (see the crate docs).
use clap::Parser;
use pico_harness::ProcessError;
use pico_localiser::corners::{CornersConfig, CornersLocaliser};
use std::path::PathBuf;
use std::process::ExitCode;

/// Where PICO is.
#[derive(Debug, clap::Parser)]
#[command(name = "pico-localiser", version)]
struct Cli {
    #[command(flatten)]
    node: pico_harness::NodeArgs,
    /// The variant.
    #[arg(long, value_enum, default_value = "odometry")]
    variant: Variant,
    /// Hot-swap generation stamped on every pose.
    #[arg(long, default_value_t = 1)]
    generation: u32,
    /// The map (EMC JSON); needed by the map variants.
    #[arg(long)]
    map: Option<PathBuf>,
    /// Parameters (TOML; see config/README.md). Defaults when omitted.
    #[arg(long)]
    config: Option<PathBuf>,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum Variant {
    /// Dead reckoning in the odometry frame.
    Odometry,
    /// The seed's corner matching on the map.
    Corners,
}

/// `config/localiser.toml`.
#[derive(Debug, Default, serde::Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
struct LocaliserConfig {
    #[serde(default)]
    corners: CornersConfig,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    pico_harness::process_main(cli.config.as_deref(), |cfg: LocaliserConfig| {
        match cli.variant {
            Variant::Odometry => {
                pico_localiser::io::run_odometry(&cli.node, cli.generation)?;
            }
            Variant::Corners => {
                let config = cli
                    .config
                    .as_deref()
                    .unwrap_or(std::path::Path::new("<defaults>"));
                cfg.corners.check().map_err(|e| {
                    ProcessError::BadInput(format!("{}: [corners] {e}", config.display()))
                })?;
                let path = cli.map.as_deref().ok_or_else(|| {
                    ProcessError::BadInput("--variant corners needs --map FILE".into())
                })?;
                let map = pico_world::Map::load(path)
                    .map_err(|e| ProcessError::BadInput(e.to_string()))?;
                let guess = CornersLocaliser::start_guess(&map);
                let loc = CornersLocaliser::new(cfg.corners, &map, guess);
                pico_localiser::io::run_corners(&cli.node, cli.generation, loc)?;
            }
        }
        Ok::<_, ProcessError>(())
    })
}
