//! The command line both binaries share: the harness options, the robot's
//! profile and its master; and how they exit.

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

/// Exit status 2, for bad input, with the message logged.
pub fn bad_input(message: &str) -> ExitCode {
    tracing::error!("{message}");
    ExitCode::from(2)
}
