//! `pico-planner`: routes on the point map (see the crate docs).
use clap::Parser;
use pico_harness::ProcessError;
use std::path::PathBuf;
use std::process::ExitCode;

/// Plans PICO's routes between the point map's points.
#[derive(Debug, clap::Parser)]
#[command(name = "pico-planner", version)]
struct Cli {
    #[command(flatten)]
    node: pico_harness::NodeArgs,
    /// The map (EMC JSON), to place cabinet points given without a position.
    #[arg(long)]
    map: PathBuf,
    /// The point map (JSON).
    #[arg(long)]
    pointmap: PathBuf,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    pico_harness::process_main(None, |(): ()| {
        let bad = |e: pico_world::WorldError| ProcessError::BadInput(e.to_string());
        let map = pico_world::Map::load(&cli.map).map_err(bad)?;
        let pm = pico_world::PointMap::load(&cli.pointmap, Some(&map)).map_err(bad)?;
        pico_planner::io::run(&cli.node, &pm)?;
        Ok::<_, ProcessError>(())
    })
}
