//! `pico-localiser` as a process.

use crate::odometry_pose;
use pico_harness::{Flow, HarnessError, Node, NodeArgs};
use pico_ipc_types::topics;

/// Runs the `odometry` variant until stopped: one pose per odometry tick.
pub fn run_odometry(args: &NodeArgs, generation: u32) -> Result<(), HarnessError> {
    let mut node = Node::new(args, topics::roles::LOCALISER)?;
    let mut odometry = node.subscribe(&topics::PERCEPTION_ODOMETRY)?;
    let mut poses = node.publisher(&topics::POSE)?;
    let mut last = None;
    node.run(|_wake| {
        while let Some(o) = odometry.receive()? {
            if last.is_some_and(|t| o.header.tick <= t) {
                continue;
            }
            last = Some(o.header.tick);
            poses.publish(odometry_pose(&o, generation))?;
        }
        Ok::<_, HarnessError>(Flow::Wait)
    })?;
    Ok(())
}
