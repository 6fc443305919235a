//! `pico-perception` as a process: scan and odometry of tick k in, the
//! conditioned pair of tick k and the tracks seen in it out.

use crate::tracker::Tracker;
use crate::{OdometryConditioner, PerceptionConfig, ScanConditioner};
use pico_harness::stage::{Stage, Wake};
use pico_harness::{HarnessError, Node, NodeArgs, Wiring};
use pico_ipc_types::topics;

/// Declares perception's stage on `w` and returns its step: the newest scan,
/// with the odometry of its tick (sent before it), conditioned.
pub fn stage<W: Wiring>(
    w: &mut W,
    cfg: &PerceptionConfig,
) -> Result<impl FnMut() -> Result<(), HarnessError> + use<W>, HarnessError> {
    let mut scans = Stage::newest(w, &topics::SCAN)?;
    let odometry = scans.latest(w, &topics::ODOMETRY, Wake::Quiet)?;
    let mut scan_out = w.publisher(&topics::PERCEPTION_SCAN)?;
    let mut odo_out = w.publisher(&topics::PERCEPTION_ODOMETRY)?;
    let mut tracks_out = w.publisher(&topics::TRACKS)?;
    let mut tracker = Tracker::default();
    let mut odo = OdometryConditioner::new();
    let cfg = cfg.clone();
    let mut conditioner = ScanConditioner::default();
    Ok(move || {
        while let Some((_, scan)) = scans.next_tick()? {
            let Some(o) = odometry.get() else { continue };
            // Both outputs carry the scan's tick: in real time the odometry of
            // that tick may not have arrived yet, and the latest one stands in.
            let mut co = odo.condition(&o);
            co.header = scan.header;
            odo_out.publish(co)?;
            let mut conditioned = scan_out.loan()?;
            conditioner.condition(&scan, &cfg, &mut conditioned);
            let odom = pico_world::Pose2::new(o.x_m, o.y_m, o.yaw_rad);
            let tracks = tracker.update(
                odom,
                conditioned.beams(),
                scan.header.stamp_s(),
                scan.header,
            );
            conditioned.send()?;
            tracks_out.publish(tracks)?;
        }
        Ok(())
    })
}

/// Runs perception until stopped.
pub fn run(args: &NodeArgs, cfg: &PerceptionConfig) -> Result<(), HarnessError> {
    let mut node = Node::new(args, topics::roles::PERCEPTION)?;
    let step = stage(&mut node, cfg)?;
    node.run_stage(step)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use pico_harness::{ClockMode, MemoryBus};
    use pico_ipc_types::{Header, Odometry, RawScan};

    fn scan(tick: u64) -> RawScan {
        let mut s = RawScan::new(Header::at(tick, tick * 33_333_333));
        s.count = 1000;
        s.ranges_m[..1000].fill(2.0);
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

    #[test]
    fn a_scan_is_conditioned_with_the_odometry_of_its_own_tick() {
        let mut bus = MemoryBus::new(ClockMode::Lockstep);
        let mut step = stage(&mut bus, &PerceptionConfig::default()).unwrap();
        // The scan of tick 1 came without its odometry: nothing yet.
        bus.publish(&topics::SCAN, scan(1)).unwrap();
        step().unwrap();
        assert!(bus.take(&topics::PERCEPTION_SCAN).is_empty());
        bus.publish(&topics::ODOMETRY, odometry(1, 0.5)).unwrap();
        step().unwrap();
        let scans = bus.take(&topics::PERCEPTION_SCAN);
        let odo = bus.take(&topics::PERCEPTION_ODOMETRY);
        assert_eq!(scans.len(), 1);
        assert_eq!(odo.len(), 1);
        assert_eq!((scans[0].header.tick, odo[0].header.tick), (1, 1));
        assert!(
            scans[0]
                .beams()
                .iter()
                .all(|b| (b.x_m.hypot(b.y_m) - 2.0).abs() < 1e-3)
        );
        assert_eq!(scans[0].beams().len(), 1000);
        // Odometry of tick 2 sent before its scan, as the simulator does.
        bus.publish(&topics::ODOMETRY, odometry(2, 0.75)).unwrap();
        bus.publish(&topics::SCAN, scan(2)).unwrap();
        step().unwrap();
        let odo = bus.take(&topics::PERCEPTION_ODOMETRY);
        assert_eq!(odo.len(), 1);
        assert_eq!(odo[0].header.tick, 2);
        assert!((odo[0].x_m - 0.75).abs() < 1e-9, "{:?}", odo[0].x_m);
    }

    #[test]
    fn the_stage_is_wired_as_the_ring_declares() {
        let mut bus = MemoryBus::new(ClockMode::Lockstep);
        let _step = stage(&mut bus, &PerceptionConfig::default()).unwrap();
        bus.matches_spec("perception").unwrap();
    }
}
