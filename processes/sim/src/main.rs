//! `pico-sim`: the simulated PICO (see the crate docs).
use clap::Parser;
use std::process::ExitCode;

mod cli;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    pico_harness::logging::init();
    match pico_sim::io::run(&cli.node, &cli.options()) {
        Ok(_) | Err(pico_sim::io::SimRunError::Harness(pico_harness::HarnessError::Checked)) => {
            ExitCode::SUCCESS
        }
        Err(e) if e.is_bad_input() => {
            tracing::error!("{e}");
            ExitCode::from(2)
        }
        Err(e) => {
            tracing::error!("{e}");
            ExitCode::FAILURE
        }
    }
}
