//! `pico-probe`: a worker for tests and demos (see the crate docs).
use clap::Parser;
use std::process::ExitCode;

mod cli;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    pico_harness::logging::init();
    match pico_probe::run(cli.into()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e)
            if matches!(
                e.downcast_ref::<pico_harness::HarnessError>(),
                Some(pico_harness::HarnessError::Checked)
            ) =>
        {
            ExitCode::SUCCESS
        }
        Err(e) => {
            tracing::error!("{e:#}");
            ExitCode::FAILURE
        }
    }
}
