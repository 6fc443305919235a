//! `pico-detection`: the seed's wall finding (see the crate docs).
use clap::Parser;
use std::process::ExitCode;

/// Finds walls, corners, dead spots and doorway gaps in the conditioned scan.
#[derive(Debug, clap::Parser)]
#[command(name = "pico-detection", version)]
struct Cli {
    #[command(flatten)]
    args: pico_harness::ProcessArgs,
}

fn main() -> ExitCode {
    let Cli { args } = Cli::parse();
    pico_harness::process_main(args.config.as_deref(), |cfg| {
        pico_detection::io::run(&args.node, &cfg)
    })
}
