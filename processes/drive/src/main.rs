//! `pico-drive`: the only process that commands the base (see the crate docs).
use clap::Parser;
use pico_harness::ProcessError;
use std::path::PathBuf;
use std::process::ExitCode;

/// Drive control: S-curves, the potential field, target-based driving, limits.
#[derive(Debug, clap::Parser)]
#[command(name = "pico-drive", version)]
struct Cli {
    #[command(flatten)]
    args: pico_harness::ProcessArgs,
    /// The known map (EMC JSON), if there is one: its walls and cabinets
    /// where the laser does not look are judged as what it sees.
    #[arg(long)]
    map: Option<PathBuf>,
}

fn main() -> ExitCode {
    let Cli { args, map } = Cli::parse();
    pico_harness::process_main(args.config.as_deref(), |cfg| {
        let map = map
            .as_deref()
            .map(pico_world::Map::load)
            .transpose()
            .map_err(|e| ProcessError::BadInput(e.to_string()))?;
        pico_drive::io::run(&args.node, &cfg, map.as_ref())?;
        Ok::<_, ProcessError>(())
    })
}
