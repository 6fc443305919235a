//! `pico-drive` as a process: target, pose and scan of tick k in, the base
//! command of tick k out.

use crate::{Drive, DriveConfig};
use pico_harness::lockstep::{StampedInbox, TickGate};
use pico_harness::{Flow, HarnessError, Node, NodeArgs};
use pico_ipc_types::{AlertKind, Header, topics};

/// Ticks after its stamp at which a supervisor's alert acts (0.5 s).
pub const ALERT_DELAY_TICKS: u64 = 15;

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
    // The supervisor's escalations act at a tick fixed by their stamp.
    let mut escalations = StampedInbox::new(ALERT_DELAY_TICKS);
    node.run(|_wake| {
        while let Some(a) = alerts.receive()? {
            if a.kind() == Ok(AlertKind::StandstillEscalated) {
                escalations.push(a.header.tick, gate.last(), ());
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
        if !escalations.due(tick).is_empty() {
            tracing::warn!(tick, late = escalations.late(), "recovery motion requested by the supervisor");
            drive.request_recovery();
        }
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
