//! `pico-base-ros`: the set's base on a real robot (see the crate docs).
use clap::Parser;
use pico_base_ros::bridge::{self, BridgeError};
use pico_base_ros::cli::{RobotArgs, bad_input};
use std::process::ExitCode;

/// The set's base on a real robot: the robot's ROS 1 laser and odometry in,
/// drive's commands out as Twist, zero velocity whenever drive falls silent,
/// the set stops or the master goes away.
#[derive(Debug, Parser)]
#[command(name = "pico-base-ros", version)]
struct Cli {
    #[command(flatten)]
    args: RobotArgs,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    pico_harness::logging::init();
    let (profile, master) = match cli.args.resolve() {
        Ok(v) => v,
        Err(e) => return bad_input(&e),
    };
    match bridge::run(&cli.args.node, profile, master) {
        Ok(_) | Err(BridgeError::Harness(pico_harness::HarnessError::Checked)) => ExitCode::SUCCESS,
        Err(e @ BridgeError::Lockstep) => bad_input(&e.to_string()),
        Err(e) => {
            tracing::error!("{e}");
            ExitCode::FAILURE
        }
    }
}
