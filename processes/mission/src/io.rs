//! `pico-mission` as a process: features, pose and scan of tick k in, the
//! drive target of tick k and every announcement out.

use crate::escape::{EscapeConfig, EscapeMission};
use pico_harness::lockstep::TickGate;
use pico_harness::{Flow, HarnessError, Node, NodeArgs};
use pico_ipc_types::{Header, topics};

/// Runs the escape chart until stopped.
pub fn run_escape(args: &NodeArgs, cfg: &EscapeConfig) -> Result<(), HarnessError> {
    let mut node = Node::new(args, topics::roles::MISSION)?;
    let mut features = node.subscribe(&topics::FEATURES)?;
    let mut poses = node.subscribe(&topics::POSE)?;
    let mut scans = node.subscribe(&topics::PERCEPTION_SCAN)?;
    let mut targets = node.publisher(&topics::DRIVE_TARGET)?;
    let mut states = node.publisher(&topics::MISSION_STATE)?;
    let clock = node.clock();
    let mut gate = TickGate::new();
    let mut mission = EscapeMission::new(cfg.clone());
    let mut announced = false;
    node.run(|_wake| {
        features.refresh()?;
        poses.refresh()?;
        scans.refresh()?;
        let (Some(f), Some(p), Some(s)) = (features.latest(), poses.latest(), scans.latest())
        else {
            return Ok(Flow::Wait);
        };
        let Some(tick) = gate.ready(
            clock,
            Some(f.header.tick),
            &[Some(p.header.tick), Some(s.header.tick)],
        ) else {
            return Ok(Flow::Wait);
        };
        let t_s = s.header.stamp_s();
        if !announced {
            announced = true;
            mission
                .chart
                .say("I am PICO. I will find the way out of this room.");
        }
        let out = mission.step(p, f, s, t_s);
        for mut said in mission.chart.said.drain(..) {
            said.header = Header::at(tick, s.header.stamp_ns);
            tracing::info!(tick, "{} → {}: {}", said.from, said.to, said.text);
            states.publish(said)?;
        }
        let mut target = out.target;
        target.header = Header::at(tick, s.header.stamp_ns);
        targets.publish(target)?;
        Ok::<_, HarnessError>(Flow::Wait)
    })?;
    Ok(())
}
