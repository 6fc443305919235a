//! `pico-drive`: the only process that commands the base (see the crate docs).
use clap::Parser;
use std::process::ExitCode;

/// Drive control: S-curves, the potential field, target-based driving, limits.
#[derive(Debug, clap::Parser)]
#[command(name = "pico-drive", version)]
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
        pico_drive::io::run(&cli.node, &cfg)
    })
}
