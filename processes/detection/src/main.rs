//! `pico-detection`: the seed's wall finding (see the crate docs).
use clap::Parser;
use std::process::ExitCode;

/// Finds walls, corners, dead spots and doorway gaps in the conditioned scan.
#[derive(Debug, clap::Parser)]
#[command(name = "pico-detection", version)]
struct Cli {
    #[command(flatten)]
    node: pico_harness::NodeArgs,
    /// Parameters (TOML; see config/README.md). Defaults when omitted.
    #[arg(long)]
    config: Option<std::path::PathBuf>,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    pico_harness::process_main(cli.config.as_deref(), |cfg| {
        pico_detection::io::run(&cli.node, &cfg)
    })
}
