//! The robot's side over ROS 2's rmw_zenoh: the simulated PICO served by
//! `pico-ros-robot` and the robot sets driving it through `pico-base-ros`,
//! both built with the `zenoh` feature, through a Zenoh router that is
//! Eclipse Zenoh's own (`tests/py/zenoh_peer.py`, the `eclipse-zenoh`
//! Python API, which nobody here wrote); every process inside a private
//! network namespace with only `lo`. Needs root for the namespace (CI runs
//! as root) and `--features zenoh` (`.ci/run` runs it so).
#![cfg(feature = "zenoh")]
// Tests time their watchdogs by the wall clock.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::disallowed_methods)]

use pico_tests::ros2::{ZENOH, open_hospital_heard};

/// ROS 2 Jazzy's type hash of `geometry_msgs/msg/Twist`.
const TWIST_HASH: &str = "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a";

/// The liveliness tokens put (and still live at the end) of `node`: their
/// entity kind, topic and hash.
fn tokens_of(lines: &[serde_json::Value], node: &str) -> Vec<(String, String, String)> {
    lines
        .iter()
        .filter(|v| v["topic"] == "token" && v["put"] == true)
        .filter_map(|v| {
            let p: Vec<&str> = v["key"].as_str()?.split('/').collect();
            (p.len() >= 9 && p[8] == node).then(|| {
                let at = |i: usize| p.get(i).map_or(String::new(), |s| (*s).to_owned());
                (at(5), at(9), at(11))
            })
        })
        .collect()
}

#[test]
fn the_open_hospital_through_rmw_zenoh_and_zenoh_hears_the_keys_and_the_tokens() {
    let (lines, ready) = open_hospital_heard(ZENOH);
    // The data keys carry the standard messages' type hashes: Twist's as
    // ROS 2 publishes it, the others as the peer computed them.
    let keys: Vec<&str> = lines
        .iter()
        .filter(|v| v["topic"] == "key")
        .filter_map(|v| v["key"].as_str())
        .collect();
    let h = &ready["hashes"];
    for want in [
        format!("0/pico/cmd_vel/geometry_msgs::msg::dds_::Twist_/{TWIST_HASH}"),
        format!(
            "0/pico/laser/sensor_msgs::msg::dds_::LaserScan_/{}",
            h["laser"].as_str().unwrap()
        ),
        format!(
            "0/pico/odom/nav_msgs::msg::dds_::Odometry_/{}",
            h["odom"].as_str().unwrap()
        ),
    ] {
        assert!(keys.contains(&want.as_str()), "no {want} in {keys:#?}");
    }
    // Each message with rmw_zenoh's attachment, numbered from 1 on.
    let seqs: Vec<i64> = lines
        .iter()
        .filter(|v| v["topic"] == "cmd_vel")
        .map(|v| {
            assert_eq!(v["att"]["len"], 33, "{v}");
            v["att"]["seq"].as_i64().unwrap()
        })
        .collect();
    assert!(seqs.windows(2).all(|w| w[1] > w[0]), "sequence numbers");
    let laser = lines.iter().find(|v| v["topic"] == "laser").unwrap();
    assert_eq!(laser["beams"], 1000, "{laser}");
    assert!(lines.iter().any(|v| v["topic"] == "odom"));
    // What `ros2 node list` and `ros2 topic info` read: the nodes and their
    // endpoints, announced by liveliness tokens.
    let base = tokens_of(&lines, "pico_base");
    for (kind, topic) in [
        ("NN", ""),
        ("MP", "%pico%cmd_vel"),
        ("MP", "%pico%speak"),
        ("MS", "%pico%laser"),
        ("MS", "%pico%odom"),
    ] {
        assert!(
            base.iter().any(|(k, t, _)| k == kind && t == topic),
            "no {kind} {topic} token of pico_base in {base:#?}"
        );
    }
    assert!(
        base.iter()
            .any(|(k, _, hash)| k == "MP" && hash == TWIST_HASH),
        "{base:#?}"
    );
    let robot = tokens_of(&lines, "pico_simulated_robot");
    assert!(
        robot
            .iter()
            .any(|(k, t, _)| k == "MP" && t == "%pico%laser"),
        "{robot:#?}"
    );
    // Another type name, another hash, another domain: nothing arrives.
    let controls = lines.iter().find(|v| v["topic"] == "controls").unwrap();
    for k in ["wrong_type", "wrong_hash", "other_domain"] {
        assert_eq!(controls[k], 0, "{controls}");
    }
}

#[test]
fn a_zenoh_robot_s_laser_reaches_perception_and_its_leaving_and_return_are_noticed() {
    pico_tests::ros2::a_robot_leaves_and_returns(ZENOH);
}

#[test]
fn killing_drive_stops_the_robot_over_rmw_zenoh_within_0_3_s_and_the_robot_gone_and_back_drives_again()
 {
    pico_tests::ros2::drive_killed_then_the_robot_node(ZENOH);
}
