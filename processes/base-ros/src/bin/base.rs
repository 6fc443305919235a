//! `pico-base-ros`: the set's base on a real robot (see the crate docs).
use clap::Parser;
use pico_base_ros::bridge::Resume;
use pico_base_ros::cli::RobotArgs;
use std::process::ExitCode;

/// The set's base on a real robot: the robot's laser and odometry in over
/// ROS 1 or ROS 2, drive's commands out as Twist, zero velocity whenever
/// drive falls silent, the set stops or the robot's side goes away.
#[derive(Debug, Parser)]
#[command(name = "pico-base-ros", version)]
struct Cli {
    #[command(flatten)]
    args: RobotArgs,
    /// The first tick (a restarted bridge goes on from the ticks the set
    /// has seen; the supervisor passes it).
    #[arg(long, default_value_t = 0)]
    from_tick: u64,
    /// The first tick's time, ns (with `--from-tick`).
    #[arg(long, default_value_t = 0)]
    from_ns: u64,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let from = Resume {
        tick: cli.from_tick,
        ns: cli.from_ns,
    };
    pico_base_ros::cli::main(&cli.args, |args, profile, ros| {
        pico_base_ros::bridge::run(args, profile, ros, from)
    })
}
