//! The command line both binaries share: the harness options, the robot's
//! profile and its master; and how they exit.

use crate::RunError;
use crate::profile::{self, Profile};
use pico_harness::NodeArgs;
use std::path::PathBuf;
use std::process::ExitCode;

/// `pico-base-ros` / `pico-ros-robot` options.
#[derive(Debug, clap::Args)]
pub struct RobotArgs {
    /// Harness options.
    #[command(flatten)]
    pub node: NodeArgs,
    /// The robot's profile (`config/robots/<name>.toml`).
    #[arg(long)]
    pub robot: PathBuf,
    /// The ROS master (default: `ROS_MASTER_URI`, else the profile's).
    #[arg(long, env = "ROS_MASTER_URI")]
    pub master: Option<String>,
}

impl RobotArgs {
    /// The profile and the master to use; an error names the file, the
    /// key or the option.
    pub fn resolve(&self) -> Result<(Profile, String), String> {
        let p = Profile::load(&self.robot).map_err(|e| e.to_string())?;
        let master = match &self.master {
            Some(m) if !m.is_empty() => {
                profile::check_master(m)
                    .map_err(|e| format!("--master (or ROS_MASTER_URI) {e}"))?;
                m.clone()
            }
            _ => p.master_uri.clone(),
        };
        Ok((p, master))
    }
}

/// A binary's `main`: logging, the profile and master resolved (exit 2
/// naming what is wrong), then `run`; exit 0 when it stopped as asked or
/// only checked its input, 2 for bad input, 1 otherwise.
pub fn main<T>(
    args: &RobotArgs,
    run: impl FnOnce(&NodeArgs, Profile, String) -> Result<T, RunError>,
) -> ExitCode {
    pico_harness::logging::init();
    let (profile, master) = match args.resolve() {
        Ok(v) => v,
        Err(e) => return bad_input(&e),
    };
    match run(&args.node, profile, master) {
        Ok(_) | Err(RunError::Harness(pico_harness::HarnessError::Checked)) => ExitCode::SUCCESS,
        Err(e @ RunError::Lockstep) => bad_input(&e.to_string()),
        Err(e) => {
            tracing::error!("{e}");
            ExitCode::FAILURE
        }
    }
}

fn bad_input(message: &str) -> ExitCode {
    tracing::error!("{message}");
    ExitCode::from(2)
}
