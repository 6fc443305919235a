//! `pico-ros-robot`: a simulated PICO served on ROS (see the crate docs).
use clap::Parser;
use pico_base_ros::cli::RobotArgs;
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
    pico_base_ros::cli::main(&cli.args, pico_base_ros::robot::run)
}
