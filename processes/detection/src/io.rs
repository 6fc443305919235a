//! `pico-detection` as a process: the conditioned scan of tick k in, the
//! features of tick k out.

use crate::{DetectionConfig, Detector};
use pico_harness::stage::Stage;
use pico_harness::{HarnessError, Node, NodeArgs, Wiring};
use pico_ipc_types::topics;

/// Declares detection's stage on `w` and returns its step: every conditioned
/// scan, in order, answered with its features (a repeated tick, from a
/// restarted upstream, is skipped).
pub fn stage<W: Wiring>(
    w: &mut W,
    cfg: &DetectionConfig,
) -> Result<impl FnMut() -> Result<(), HarnessError> + use<W>, HarnessError> {
    let mut scans = Stage::every(w, &topics::PERCEPTION_SCAN)?;
    let mut out = w.publisher(&topics::FEATURES)?;
    let mut detector = Detector::new(cfg.clone());
    Ok(move || {
        while let Some((_, scan)) = scans.next_tick()? {
            let mut features = out.loan()?;
            detector.detect(&scan, &mut features);
            features.send()?;
        }
        Ok(())
    })
}

/// Runs detection until stopped.
pub fn run(args: &NodeArgs, cfg: &DetectionConfig) -> Result<(), HarnessError> {
    let mut node = Node::new(args, topics::roles::DETECTION)?;
    let step = stage(&mut node, cfg)?;
    node.run_stage(step)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use pico_harness::{ClockMode, MemoryBus};

    #[test]
    fn the_stage_is_wired_as_the_ring_declares() {
        let mut bus = MemoryBus::new(ClockMode::Lockstep);
        let _step = stage(&mut bus, &DetectionConfig::default()).unwrap();
        bus.matches_spec("detection").unwrap();
    }
}
