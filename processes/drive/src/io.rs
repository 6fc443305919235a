//! `pico-drive` as a process: target, pose and scan of tick k in, the base
//! command of tick k out.

use crate::{Drive, DriveConfig};
use pico_harness::lockstep::TickGate;
use pico_harness::{Flow, HarnessError, Node, NodeArgs};
use pico_ipc_types::{Header, Odometry, topics};
use pico_world::standstill::{Stall, StandstillWatch};

/// Runs drive until stopped.
pub fn run(args: &NodeArgs, cfg: &DriveConfig) -> Result<(), HarnessError> {
    let mut node = Node::new(args, topics::roles::DRIVE)?;
    let mut targets = node.subscribe(&topics::DRIVE_TARGET)?;
    // The target wakes it: the pose and the scan it was computed from, and
    // the odometry of the tick, were all sent before it.
    let mut poses = node.subscribe_quiet(&topics::POSE)?;
    let mut live = pico_ipc_types::LiveGeneration::new();
    let mut scans = node.subscribe_quiet(&topics::PERCEPTION_SCAN)?;
    let mut odometry = node.subscribe_quiet(&topics::ODOMETRY)?;
    let mut commands = node.publisher(&topics::BASE_COMMAND)?;
    let clock = node.clock();
    let mut gate = TickGate::new();
    let mut drive = Drive::new(cfg.clone());
    // The no-stall rule, judged as the supervisor judges it, on the base's
    // odometry of the ticks before the one handled: in lockstep those have
    // all arrived, so the recovery motion starts at the same tick every run.
    let mut watch = StandstillWatch::new(args.standstill_warn_s, args.standstill_escalate_s);
    let mut unwatched: std::collections::VecDeque<Odometry> = Default::default();
    node.run(|_wake| {
        while let Some(o) = odometry.receive()? {
            unwatched.push_back(*o);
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
        while let Some(o) = unwatched.front().filter(|o| o.header.tick < tick).copied() {
            unwatched.pop_front();
            if let Some(Stall::Escalate(s)) = watch.observe(o.x_m, o.y_m, o.yaw_rad, o.header.stamp_s()) {
                tracing::warn!(tick, "PICO has stood still for {s:.1} s: recovery motion");
                drive.request_recovery();
            }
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
