//! `pico-base-ros`: the set's base on a real robot (see the crate docs).
use clap::Parser;
use pico_base_ros::cli::RobotArgs;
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
    pico_base_ros::cli::main(&cli.args, pico_base_ros::bridge::run)
}
