//! The robot's side over ROS 2 DDS: the simulated PICO served on ROS 2 by
//! `pico-ros-robot` (its referee judges) and the robot sets driving it
//! through `pico-base-ros`, every process inside a private network
//! namespace with only `lo`, so that nothing reaches beyond this machine.
//! Checked with Eclipse Cyclone DDS (`tests/py/dds_peer.py`, the
//! `cyclonedds` Python binding), which nobody here wrote. Needs root for
//! the namespace (CI runs as root).
// Tests time their watchdogs by the wall clock.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::disallowed_methods)]

use pico_tests::NetNs;
use pico_tests::ros2::{DDS, Pair, assert_clean_success};

/// The run of `scenario` through ROS 2 DDS driven by `set`; its report.
fn judged_run(
    ns: &NetNs,
    scenario: &str,
    set: &str,
    run_extra: &[&str],
    up_extra: &[&str],
) -> serde_json::Value {
    Pair::start(DDS, ns, scenario, set, run_extra, up_extra).report()
}

#[test]
fn the_open_hospital_through_ros2_dds_and_cyclone_hears_the_topics_and_the_nodes() {
    let (lines, _) = pico_tests::ros2::open_hospital_heard(DDS);
    let laser = lines
        .iter()
        .find(|v| v["topic"] == "laser")
        .expect("a scan heard");
    assert_eq!(laser["beams"], 1000, "{laser}");
    assert!(
        laser["sec"].as_i64().unwrap() > 1_600_000_000,
        "stamped by the wall clock: {laser}"
    );
    assert!(lines.iter().any(|v| v["topic"] == "odom"));
    // What `ros2 node list` reads: each node with its readers and writers
    // (the bridge: laser and odometry in; command and speech out).
    let node = |name: &str| {
        lines
            .iter()
            .filter(|v| v["topic"] == "nodes" && v["node"] == name)
            .map(|v| {
                (
                    v["readers"].as_u64().unwrap(),
                    v["writers"].as_u64().unwrap(),
                )
            })
            .max()
    };
    let (readers, writers) = node("/pico_base").expect("ros2 node list would lack /pico_base");
    assert!(
        readers >= 2 && writers >= 2,
        "{readers} readers, {writers} writers"
    );
    assert!(node("/pico_simulated_robot").is_some());
    // Without `rt/`, or with another type name, nothing matches.
    let controls = lines
        .iter()
        .find(|v| v["topic"] == "controls")
        .expect("the controls' counts");
    assert_eq!(
        (
            controls["no_prefix"].as_u64(),
            controls["wrong_type"].as_u64()
        ),
        (Some(0), Some(0)),
        "{controls}"
    );
}

#[test]
fn an_escape_room_through_ros2_dds() {
    let ns = NetNs::start();
    let rep = judged_run(&ns, "escape-2019.toml", "escape-robot", &[], &[]);
    assert_clean_success(&rep);
}

#[test]
fn a_cyclone_dds_robot_s_best_effort_laser_reaches_perception_and_its_leaving_and_return_are_noticed()
 {
    pico_tests::ros2::a_robot_leaves_and_returns(DDS);
}

#[test]
fn killing_drive_stops_the_robot_over_ros2_within_0_3_s_and_the_robot_gone_and_back_drives_again() {
    pico_tests::ros2::drive_killed_then_the_robot_node(DDS);
}
