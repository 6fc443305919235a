//! PICO's base on a real robot.
//!
//! `pico-base-ros` is the set's base when PICO is a real robot: it turns the
//! robot's ROS 1 or ROS 2 (DDS) topics (a `sensor_msgs/LaserScan`, a
//! `nav_msgs/Odometry`) into the set's `sensors/scan` and
//! `sensors/odometry`, one tick per scan, and drive's `base/command` into
//! the robot's `geometry_msgs/Twist`, capped to the robot's profile, with
//! zero velocity whenever drive falls silent, the set stops or the robot's
//! side (a ROS 1 master, the ROS 2 publishers) goes away. What the mission
//! says goes to the robot's speech topic.
//!
//! `pico-ros-robot` is the other side, for tests and for trying a set
//! before the robot: it serves a simulator's PICO on the same ROS topics,
//! as the course's simulator does.
//!
//! The algorithms are plain functions ([`convert`], [`bridge`]); the ROS
//! node (roslibrust for ROS 1, ros2-client for ROS 2) runs on tokio inside
//! [`link`], and the harness loop stays synchronous.

pub mod bridge;
pub mod cli;
pub mod clock;
pub mod convert;
pub mod link;
pub mod profile;
pub mod robot;

/// The ROS message types, generated at build time from the definitions in
/// `msg/` (the standard ones, vendored so that building needs no ROS).
#[allow(
    missing_docs,
    clippy::all,
    clippy::unwrap_used,
    clippy::expect_used,
    unused_imports
)]
pub mod msgs {
    include!(concat!(env!("OUT_DIR"), "/msgs.rs"));
}

/// Why `pico-base-ros` or `pico-ros-robot` stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The set's shared memory failed.
    #[error(transparent)]
    Harness(#[from] pico_harness::HarnessError),
    /// The ROS side could not start.
    #[error(transparent)]
    Link(#[from] link::LinkError),
    /// The bridge was asked to run in lockstep (bad input: exit status 2).
    #[error(
        "pico-base-ros drives a real robot, whose time nobody can hold: it runs in real time only (`--clock realtime`, as `pico up` starts it)"
    )]
    Lockstep,
}
