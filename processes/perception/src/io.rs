//! `pico-perception` as a process: scan and odometry of tick k in, the
//! conditioned pair of tick k out.

use crate::{OdometryConditioner, PerceptionConfig, condition_scan};
use pico_harness::lockstep::TickGate;
use pico_harness::{Flow, HarnessError, Node, NodeArgs};
use pico_ipc_types::topics;

/// Runs perception until stopped.
pub fn run(args: &NodeArgs, cfg: &PerceptionConfig) -> Result<(), HarnessError> {
    let mut node = Node::new(args, topics::roles::PERCEPTION)?;
    let mut scans = node.subscribe(&topics::SCAN)?;
    let mut odometry = node.subscribe_quiet(&topics::ODOMETRY)?;
    let mut scan_out = node.publisher(&topics::PERCEPTION_SCAN)?;
    let mut odo_out = node.publisher(&topics::PERCEPTION_ODOMETRY)?;
    let clock = node.clock();
    let mut gate = TickGate::new();
    let mut odo = OdometryConditioner::new();
    node.run(|_wake| {
        scans.refresh()?;
        odometry.refresh()?;
        let (Some(scan), Some(o)) = (scans.latest(), odometry.latest()) else {
            return Ok(Flow::Wait);
        };
        if gate
            .ready(clock, Some(scan.header.tick), &[Some(o.header.tick)])
            .is_some()
        {
            // Both outputs carry the scan's tick: in real time the odometry of
            // that tick may not have arrived yet, and the latest one stands in.
            let mut co = odo.condition(o);
            co.header = scan.header;
            odo_out.publish(co)?;
            let mut conditioned = scan_out.loan()?;
            condition_scan(scan, cfg, &mut conditioned);
            conditioned.send()?;
        }
        Ok::<_, HarnessError>(Flow::Wait)
    })?;
    Ok(())
}
