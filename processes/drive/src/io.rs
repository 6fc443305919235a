//! `pico-drive` as a process: target, pose and scan of tick k in, the base
//! command of tick k out.

use crate::{Drive, DriveConfig};
use pico_harness::lockstep::TickGate;
use pico_harness::{Flow, HarnessError, Node, NodeArgs};
use pico_ipc_types::{AlertKind, Header, topics};

/// Runs drive until stopped.
pub fn run(args: &NodeArgs, cfg: &DriveConfig) -> Result<(), HarnessError> {
    let mut node = Node::new(args, topics::roles::DRIVE)?;
    let mut targets = node.subscribe(&topics::DRIVE_TARGET)?;
    let mut poses = node.subscribe(&topics::POSE)?;
    let mut live = pico_ipc_types::LiveGeneration::new();
    let mut scans = node.subscribe(&topics::PERCEPTION_SCAN)?;
    let mut alerts = node.subscribe(&topics::ALERT)?;
    let mut commands = node.publisher(&topics::BASE_COMMAND)?;
    let clock = node.clock();
    let mut gate = TickGate::new();
    let mut drive = Drive::new(cfg.clone());
    node.run(|_wake| {
        while let Some(a) = alerts.receive()? {
            if a.kind() == Ok(AlertKind::StandstillEscalated) {
                tracing::warn!("recovery motion requested by the supervisor");
                drive.request_recovery();
            }
        }
        targets.refresh()?;
        poses.refresh_with(|p| live.follow(p))?;
        scans.refresh()?;
        let (Some(target), Some(scan)) = (targets.latest(), scans.latest()) else {
            return Ok(Flow::Wait);
        };
        let pose = poses.latest().copied();
        let Some(tick) = gate.ready(clock, Some(target.header.tick), &[Some(scan.header.tick), pose.map(|p| p.header.tick)]) else {
            return Ok(Flow::Wait);
        };
        let t_s = scan.header.stamp_s();
        let (mut cmd, notes) = drive.step(target, pose.as_ref(), scan.beams(), t_s, 1.0 / 30.0);
        if notes.refused {
            tracing::warn!(tick, "refused a drive target with absurd values");
        }
        tracing::debug!(tick, ?notes, target = ?target.mode(), vx = cmd.vx_mps, vy = cmd.vy_mps, wz = cmd.wz_radps, "step");
        cmd.header = Header::at(tick, scan.header.stamp_ns);
        commands.publish(cmd)?;
        Ok::<_, HarnessError>(Flow::Wait)
    })?;
    Ok(())
}
