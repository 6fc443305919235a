//! `pico-drive`: the only process that commands the base (see the crate docs).
use clap::Parser;
use std::process::ExitCode;

/// Drive control: S-curves, the potential field, target-based driving, limits.
#[derive(Debug, clap::Parser)]
#[command(name = "pico-drive", version)]
struct Cli {
    #[command(flatten)]
    args: pico_harness::ProcessArgs,
}

fn main() -> ExitCode {
    let Cli { args } = Cli::parse();
    pico_harness::process_main(args.config.as_deref(), |cfg| {
        pico_drive::io::run(&args.node, &cfg)
    })
}
