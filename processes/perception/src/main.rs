//! `pico-perception`: conditions scan and odometry (see the crate docs).
use clap::Parser;
use std::process::ExitCode;

/// Conditions PICO's laser scan and odometry.
#[derive(Debug, clap::Parser)]
#[command(name = "pico-perception", version)]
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
        pico_perception::io::run(&cli.node, &cfg)
    })
}
