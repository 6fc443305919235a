//! A stage over real iceoryx2 ports: the gating the in-memory tests check
//! (`stage_tests.rs`) holds on shared memory too, and a node keeps to what
//! its role declares in the ring.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use pico_harness::stage::{Stage, Wake};
use pico_harness::{HarnessError, Instance, Node, NodeArgs};
use pico_ipc_types::{Header, Odometry, RawScan, topics};

fn scan(tick: u64) -> RawScan {
    let mut s: RawScan = zerocopy::FromZeros::new_zeroed();
    s.header = Header::at(tick, tick * 33_333_333);
    s
}

fn odometry(tick: u64, x_m: f64) -> Odometry {
    Odometry {
        header: Header::at(tick, tick * 33_333_333),
        x_m,
        y_m: 0.0,
        yaw_rad: 0.0,
    }
}

/// Polls the stage until it hands out a tick, for about 2 s.
fn next(stage: &mut Stage<RawScan>) -> Option<u64> {
    for _ in 0..400 {
        if let Some((tick, _)) = stage.next_tick().unwrap() {
            return Some(tick);
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    None
}

#[test]
fn a_lockstep_stage_on_shared_memory_waits_for_the_odometry_of_its_tick() {
    let name = format!("stage{}", std::process::id());
    let instance = Instance::new(&name).unwrap();
    {
        // Perception's declaration, in its own node; the base in another.
        let mut node = Node::new(
            &NodeArgs::for_tests(&name, "perception"),
            topics::roles::PERCEPTION,
        )
        .unwrap();
        let mut base =
            Node::new(&NodeArgs::for_tests(&name, "base"), topics::roles::OTHER).unwrap();
        let mut scans_out = base.publisher(&topics::SCAN).unwrap();
        let mut odometry_out = base.publisher(&topics::ODOMETRY).unwrap();
        let mut stage = Stage::newest(&mut node, &topics::SCAN).unwrap();
        let odo = stage
            .latest(&mut node, &topics::ODOMETRY, Wake::Quiet)
            .unwrap();
        // The scan of tick 1 without its odometry: no tick yet.
        scans_out.publish(scan(1)).unwrap();
        std::thread::sleep(std::time::Duration::from_millis(50));
        assert!(stage.next_tick().unwrap().is_none());
        odometry_out.publish(odometry(1, 0.5)).unwrap();
        assert_eq!(next(&mut stage), Some(1));
        assert_eq!(odo.get().map(|o| (o.header.tick, o.x_m)), Some((1, 0.5)));
        // Tick 2's odometry before its scan (as the simulator sends them):
        // handled at once, with that odometry; tick 1 again is skipped.
        odometry_out.publish(odometry(2, 0.7)).unwrap();
        scans_out.publish(scan(2)).unwrap();
        assert_eq!(next(&mut stage), Some(2));
        assert_eq!(odo.get().map(|o| o.header.tick), Some(2));
        scans_out.publish(scan(1)).unwrap();
        assert_eq!(next(&mut stage), None);
    }
    instance.remove_leftovers().unwrap();
}

#[test]
fn a_node_refuses_a_service_its_role_does_not_declare() {
    let name = format!("ring{}", std::process::id());
    let instance = Instance::new(&name).unwrap();
    {
        let mut node =
            Node::new(&NodeArgs::for_tests(&name, "drive"), topics::roles::DRIVE).unwrap();
        // Drive reads the tracks as the newest sample: declared.
        let mut stage = Stage::newest(&mut node, &topics::DRIVE_TARGET).unwrap();
        assert!(
            stage
                .latest(&mut node, &topics::TRACKS, Wake::Quiet)
                .is_ok()
        );
        // The ground truth, the pose written, the scan read as a trigger:
        // none is drive's.
        fn said<T>(r: Result<T, HarnessError>) -> String {
            r.err().map(|e| e.to_string()).unwrap_or_default()
        }
        let e = said(node.subscribe(&topics::TRUTH));
        assert!(e.contains("drive reads `sim/truth`"), "{e}");
        let e = said(node.publisher(&topics::POSE));
        assert!(e.contains("drive writes `world/pose`"), "{e}");
        let e = said(Stage::newest(&mut node, &topics::PERCEPTION_SCAN));
        assert!(e.contains("reads as trigger `perception/scan`"), "{e}");
        // A tool's node (a tap) is not bound by the ring.
        let mut tap = Node::new(&NodeArgs::for_tests(&name, "tap"), topics::roles::OTHER).unwrap();
        assert!(tap.subscribe(&topics::TRUTH).is_ok());
    }
    instance.remove_leftovers().unwrap();
}
