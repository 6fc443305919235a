//! `pico-detection` as a process: the conditioned scan of tick k in, the
//! features of tick k out.

use crate::{DetectionConfig, Detector};
use pico_harness::{Flow, HarnessError, Node, NodeArgs};
use pico_ipc_types::topics;

/// Runs detection until stopped.
pub fn run(args: &NodeArgs, cfg: &DetectionConfig) -> Result<(), HarnessError> {
    let mut node = Node::new(args, topics::roles::DETECTION)?;
    let mut scans = node.subscribe(&topics::PERCEPTION_SCAN)?;
    let mut out = node.publisher(&topics::FEATURES)?;
    let mut detector = Detector::new(cfg.clone());
    let mut last_tick = None;
    node.run(|_wake| {
        while let Some(scan) = scans.receive()? {
            // One output per tick: a repeated tick (a restarted upstream) is skipped.
            if last_tick.is_some_and(|t| scan.header.tick <= t) {
                continue;
            }
            last_tick = Some(scan.header.tick);
            let mut features = out.loan()?;
            detector.detect(&scan, &mut features);
            features.send()?;
        }
        Ok::<_, HarnessError>(Flow::Wait)
    })?;
    Ok(())
}
