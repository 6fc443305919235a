//! `pico`: run challenges, start and stop process sets, talk to the supervisor.
use clap::Parser;
use std::process::ExitCode;

mod campaign_cmd;
mod cli;
mod commands;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    pico_harness::logging::init();
    commands::dispatch(cli)
}
