//! `pico-ros-robot`: a simulated PICO served on ROS (see the crate docs).
use clap::Parser;
use pico_base_ros::cli::{RobotArgs, bad_input};
use pico_base_ros::robot::{self, RobotError};
use std::process::ExitCode;

/// A simulated robot on ROS: the set's simulator served on the robot's
/// topics, as the course's simulator serves PICO.
#[derive(Debug, Parser)]
#[command(name = "pico-ros-robot", version)]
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
    match robot::run(&cli.args.node, &profile, master) {
        Ok(_) | Err(RobotError::Harness(pico_harness::HarnessError::Checked)) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e}");
            ExitCode::FAILURE
        }
    }
}
