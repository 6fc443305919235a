//! Maps each subcommand to the library and its errors to exit statuses:
//! 0 success, 1 mission failed or a runtime error, 2 bad input.

use crate::cli::{Cli, Cmd};
use pico_ipc_types::ControlKind;
use pico_supervisor::{client, run};
use std::path::PathBuf;
use std::process::ExitCode;

fn bin_dir() -> PathBuf {
    std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(PathBuf::from))
        .unwrap_or_else(|| PathBuf::from("."))
}

fn config_dir(cli: &Option<PathBuf>) -> PathBuf {
    if let Some(d) = cli {
        return d.clone();
    }
    let here = PathBuf::from("config");
    if here.is_dir() {
        return here;
    }
    // target/<profile>/pico → the workspace's config/
    bin_dir().join("../../config")
}

fn fail(e: &anyhow::Error) -> ExitCode {
    let bad = e.downcast_ref::<run::BadInput>().is_some();
    tracing::error!("{e:#}");
    ExitCode::from(if bad { 2 } else { 1 })
}

/// Runs the subcommand.
pub fn dispatch(cli: Cli) -> ExitCode {
    let config = config_dir(&cli.config_dir);
    match cli.command {
        Cmd::Run {
            scenario,
            cabinets,
            seed,
            realtime,
            report,
            picture,
            trace,
            instance,
            set,
        } => {
            let req = run::RunRequest {
                scenario,
                set,
                cabinets,
                seed,
                realtime,
                report,
                picture,
                trace,
                instance,
                config_dir: config,
                bin_dir: bin_dir(),
            };
            match run::run(&req) {
                Ok(r) => ExitCode::from(r.exit),
                Err(e) => fail(&e),
            }
        }
        Cmd::Up {
            set,
            scenario,
            instance,
        } => match run::up(&set, scenario.as_deref(), &instance, &config, &bin_dir()) {
            Ok(outcome) => {
                println!("the set stopped: {:?}", outcome.cause);
                match outcome.cause {
                    pico_supervisor::supervise::StopCause::Intensity(_)
                    | pico_supervisor::supervise::StopCause::StartFailed(_) => ExitCode::FAILURE,
                    _ => ExitCode::SUCCESS,
                }
            }
            Err(e) => fail(&e),
        },
        Cmd::Stop { instance } => control(instance.as_deref(), ControlKind::Stop, ""),
        Cmd::Status { instance } => control(instance.as_deref(), ControlKind::Status, ""),
        Cmd::Restart { name, instance } => {
            control(instance.as_deref(), ControlKind::Restart, &name)
        }
    }
}

fn control(instance: Option<&str>, kind: ControlKind, name: &str) -> ExitCode {
    match client::control(instance, kind, name) {
        Ok(text) => {
            println!("{}", text.trim_end());
            ExitCode::SUCCESS
        }
        Err(e) => {
            tracing::error!("{e}");
            ExitCode::FAILURE
        }
    }
}
