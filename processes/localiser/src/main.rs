//! `pico-localiser`: publishes PICO's pose (see the crate docs).
use clap::Parser;
use pico_harness::ProcessError;
use pico_harness::config::{Bounded, Range, within};
use pico_ipc_types::LocaliserVariant;
use pico_localiser::MapLocaliser;
use pico_localiser::corners::{CornersConfig, CornersLocaliser};
use pico_localiser::particles::{ParticlesConfig, ParticlesLocaliser};
use std::path::PathBuf;
use std::process::ExitCode;

/// Where PICO is.
#[derive(Debug, clap::Parser)]
#[command(name = "pico-localiser", version)]
struct Cli {
    #[command(flatten)]
    node: pico_harness::NodeArgs,
    /// The variant: odometry (dead reckoning in the odometry frame),
    /// corners (the seed's corner matching on the map) or particles (Monte
    /// Carlo localisation on the map).
    #[arg(long, default_value = "odometry", value_parser = parse_variant)]
    variant: LocaliserVariant,
    /// Hot-swap generation stamped on every pose.
    #[arg(long, default_value_t = 1)]
    generation: u32,
    /// The map (EMC JSON); needed by the map variants.
    #[arg(long)]
    map: Option<PathBuf>,
    /// Start tracking from this pose, `X,Y,YAW` in the map frame (a hot swap
    /// or a restart mid-run), instead of searching the start area.
    #[arg(long, value_parser = parse_pose, allow_hyphen_values = true)]
    initial_pose: Option<(f64, f64, f64)>,
    /// The odometry pose (`X,Y,YAW`, odometry frame) at which `--initial-pose`
    /// held: the seed is carried on by the odometry since.
    #[arg(long, value_parser = parse_pose, requires = "initial_pose", allow_hyphen_values = true)]
    initial_odometry: Option<(f64, f64, f64)>,
    /// A hot swap's replacement: once ready, start from the running
    /// localiser's newest pose (`world/pose`, an older generation) instead
    /// of `--initial-pose`, which is kept when none comes within 3 ticks.
    #[arg(long)]
    live_seed: bool,
    /// Parameters (TOML; see config/README.md). Defaults when omitted.
    #[arg(long)]
    config: Option<PathBuf>,
}

fn parse_pose(s: &str) -> Result<(f64, f64, f64), String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("`{s}`: {e}; expected X,Y,YAW"))?;
    match v[..] {
        [x, y, yaw] if v.iter().all(|c| c.is_finite()) => Ok((x, y, yaw)),
        _ => Err(format!("`{s}`: expected three finite numbers X,Y,YAW")),
    }
}

/// `--variant`: one of [`pico_ipc_types::LOCALISER_VARIANTS`].
fn parse_variant(s: &str) -> Result<LocaliserVariant, String> {
    LocaliserVariant::parse(s).map_err(|e| format!("`{s}`: {e}"))
}

/// `config/localiser.toml`.
#[derive(Debug, Default, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
struct LocaliserConfig {
    #[serde(default)]
    corners: CornersConfig,
    #[serde(default)]
    particles: ParticlesConfig,
}

impl Bounded for LocaliserConfig {
    fn ranges() -> Vec<Range> {
        let mut r = within("corners", CornersConfig::ranges());
        r.extend(within("particles", ParticlesConfig::ranges()));
        r
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    pico_harness::process_main(cli.config.as_deref(), |cfg: LocaliserConfig| {
        let bad = ProcessError::BadInput;
        let config = cli
            .config
            .as_deref()
            .unwrap_or(std::path::Path::new("<defaults>"))
            .display()
            .to_string();
        let map = || -> Result<pico_world::Map, ProcessError> {
            let path = cli
                .map
                .as_deref()
                .ok_or_else(|| bad("the map variants need --map FILE".into()))?;
            pico_world::Map::load(path).map_err(|e| bad(e.to_string()))
        };
        let mut loc: Box<dyn MapLocaliser> = match cli.variant {
            LocaliserVariant::Odometry => {
                pico_localiser::io::run_odometry(&cli.node, cli.generation)?;
                return Ok(());
            }
            LocaliserVariant::Corners => {
                cfg.corners
                    .check()
                    .map_err(|e| bad(format!("{config}: [corners] {e}")))?;
                let map = map()?;
                let guess = CornersLocaliser::start_guess(&map);
                Box::new(CornersLocaliser::new(cfg.corners, &map, guess))
            }
            LocaliserVariant::Particles => {
                cfg.particles
                    .check()
                    .map_err(|e| bad(format!("{config}: [particles] {e}")))?;
                Box::new(ParticlesLocaliser::new(cfg.particles, &map()?, 1))
            }
        };
        if let Some((x, y, yaw)) = cli.initial_pose {
            tracing::info!(x, y, yaw, "seeded");
            let odometry = cli
                .initial_odometry
                .map(|(ox, oy, oyaw)| pico_world::Pose2::new(ox, oy, oyaw));
            loc.seed(pico_world::Pose2::new(x, y, yaw), odometry);
        }
        pico_localiser::io::run_map(&cli.node, cli.generation, cli.live_seed, loc.as_mut())?;
        Ok::<_, ProcessError>(())
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_number_has_a_range() {
        let gaps = pico_harness::config::range_gaps::<super::LocaliserConfig>();
        assert!(gaps.is_empty(), "{gaps:#?}");
    }
}
