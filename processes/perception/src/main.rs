//! `pico-perception`: conditions scan and odometry (see the crate docs).
use clap::Parser;
use std::process::ExitCode;

/// Conditions PICO's laser scan and odometry.
#[derive(Debug, clap::Parser)]
#[command(name = "pico-perception", version)]
struct Cli {
    #[command(flatten)]
    args: pico_harness::ProcessArgs,
}

fn main() -> ExitCode {
    let Cli { args } = Cli::parse();
    pico_harness::process_main(args.config.as_deref(), |cfg| {
        pico_perception::io::run(&args.node, &cfg)
    })
}
