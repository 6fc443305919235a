//! `pico-drive` as a process: target, pose and scan of tick k in, the base
//! command of tick k out.

use crate::{Drive, DriveConfig};
use pico_harness::stage::{Need, Stage, Wake};
use pico_harness::watchdog::SupervisorWatch;
use pico_harness::{HarnessError, Node, NodeArgs, Wiring};
use pico_ipc_types::{BaseCommand, Header, LiveGeneration, topics};
use pico_world::Map;
use pico_world::standstill::{Stall, StandstillWatch};

/// Declares drive's stage on `w` and returns its step: the newest target,
/// with the pose and the scan it was computed from and the odometry of the
/// ticks before (all sent before the target), turned into a base command;
/// with the known `map`, if there is one.
pub fn stage<W: Wiring>(
    w: &mut W,
    args: &NodeArgs,
    cfg: &DriveConfig,
    map: Option<&Map>,
) -> Result<impl FnMut() -> Result<(), HarnessError> + use<W>, HarnessError> {
    let mut targets = Stage::newest(w, &topics::DRIVE_TARGET)?;
    let mut live = LiveGeneration::new();
    let poses = targets.latest_keeping(w, &topics::POSE, Wake::Quiet, move |p| live.follow(p))?;
    let scans = targets.latest(w, &topics::PERCEPTION_SCAN, Wake::Quiet)?;
    let tracks = targets.latest(w, &topics::TRACKS, Wake::Quiet)?;
    let odometry = targets.in_order(w, &topics::ODOMETRY, Need::Nothing)?;
    let mut commands = w.publisher(&topics::BASE_COMMAND)?;
    let mut supervisor = SupervisorWatch::new(w, args)?;
    let mut unsupervised = false;
    let mut drive = Drive::new(cfg.clone());
    if let Some(map) = map {
        drive = drive.with_map(map);
    }
    // The no-stall rule, judged as the supervisor judges it, on the base's
    // odometry up to the tick handled: the simulator sends a tick's odometry
    // before its scan, so in lockstep it has arrived, and the recovery
    // motion starts at the same tick every run.
    let mut watch = StandstillWatch::new(args.standstill_warn_s, args.standstill_escalate_s);
    let mut last_t_s: Option<f64> = None;
    let mut said_no_way = false;
    let mut blind = false;
    Ok(move || {
        while let Some((tick, target)) = targets.next_tick()? {
            let (Some(scan), Some(pose)) = (scans.get(), poses.get()) else {
                continue;
            };
            while let Some(o) = odometry.next_up_to(tick) {
                if let Some(Stall::Escalate(s)) =
                    watch.observe(o.x_m, o.y_m, o.yaw_rad, o.header.stamp_s())
                {
                    tracing::warn!(tick, "PICO has stood still for {s:.1} s: recovery motion");
                    drive.request_recovery();
                }
            }
            let t_s = scan.header.stamp_s();
            // The tracks of the same scan (perception sends both at once).
            match tracks.get() {
                Some(t) if t.header.tick == scan.header.tick => drive.see_tracks(t.tracks()),
                _ => drive.see_tracks(&[]),
            }
            let dt = step_s(last_t_s, t_s);
            last_t_s = Some(t_s);
            // Nobody watches the robot while the supervisor is silent: stop.
            if let Some(silent) = supervisor.silent_for()? {
                if !unsupervised {
                    tracing::error!(
                        tick,
                        "the supervisor has been silent for {:.1} s (stopped or hung): PICO stopped until it is back",
                        silent.as_secs_f64()
                    );
                }
                unsupervised = true;
                commands.publish(stopped(&mut drive, tick, scan.header.stamp_ns))?;
                continue;
            }
            if unsupervised {
                tracing::warn!(tick, "the supervisor beats again: PICO drives on");
                unsupervised = false;
            }
            if !Drive::can_see(scan.beams()) {
                if !blind {
                    tracing::warn!(
                        tick,
                        points = scan.beams().len(),
                        "PICO cannot see: too few usable laser points; stopped until it sees again"
                    );
                }
                blind = true;
                commands.publish(stopped(&mut drive, tick, scan.header.stamp_ns))?;
                continue;
            }
            if blind {
                tracing::info!(tick, "PICO sees again");
                blind = false;
            }
            let (mut cmd, notes) = drive.step(&target, Some(&*pose), scan.beams(), t_s, dt);
            if notes.refused {
                tracing::warn!(tick, "refused a drive target with absurd values");
            }
            if notes.no_way && !said_no_way {
                tracing::warn!(
                    tick,
                    "no safe recovery motion: every turn and slide would touch something; waiting for one"
                );
            }
            said_no_way = notes.no_way;
            tracing::debug!(tick, ?notes, target = ?target.mode(), tx = target.x_m, ty = target.y_m, px = pose.x_m, py = pose.y_m, pyaw = pose.yaw_rad, vx = cmd.vx_mps, vy = cmd.vy_mps, wz = cmd.wz_radps, "step");
            cmd.header = Header::at(tick, scan.header.stamp_ns);
            commands.publish(cmd)?;
        }
        Ok(())
    })
}

/// Drive's command to stop at once, stamped for `tick` at `stamp_ns`.
fn stopped(drive: &mut Drive, tick: u64, stamp_ns: u64) -> BaseCommand {
    let mut cmd = drive.stop_now();
    cmd.header = Header::at(tick, stamp_ns);
    cmd
}

/// The time step of a tick at `t_s` after one at `last`: the time between
/// the two scans, within [`MIN_STEP_S`, `MAX_STEP_S`] (a nominal 30 Hz tick
/// for the first), so that drive's acceleration and jerk limits hold at any
/// laser rate; none for a second target on the same scan (no time passed).
fn step_s(last: Option<f64>, t_s: f64) -> f64 {
    last.map_or(pico_ipc_types::TICK_S, |l| {
        let d = t_s - l;
        if d <= 0.0 {
            0.0
        } else {
            d.clamp(MIN_STEP_S, MAX_STEP_S)
        }
    })
}

/// The shortest step drive integrates over, s (a 10 kHz laser).
const MIN_STEP_S: f64 = 0.0001;
/// The longest step drive integrates over, s: after a longer gap drive
/// changes its speeds as if a tenth of a second had passed.
const MAX_STEP_S: f64 = 0.1;

/// Runs drive until stopped, with the known `map` if there is one.
pub fn run(args: &NodeArgs, cfg: &DriveConfig, map: Option<&Map>) -> Result<(), HarnessError> {
    let mut node = Node::new(args, topics::roles::DRIVE)?;
    let step = stage(&mut node, args, cfg, map)?;
    node.run_stage(step)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_step_is_the_time_between_scans_and_none_for_the_same_scan_again() {
        assert_eq!(step_s(None, 5.0), pico_ipc_types::TICK_S);
        assert!((step_s(Some(1.0), 1.001) - 0.001).abs() < 1e-12);
        assert_eq!(step_s(Some(1.0), 1.0), 0.0);
        assert_eq!(step_s(Some(1.0), 0.5), 0.0);
        assert_eq!(step_s(Some(1.0), 9.0), MAX_STEP_S);
        assert_eq!(step_s(Some(1.0), 1.000_000_01), MIN_STEP_S);
    }

    #[test]
    fn the_stage_is_wired_as_the_ring_declares() {
        use pico_harness::{ClockMode, MemoryBus};
        let mut bus = MemoryBus::new(ClockMode::Lockstep);
        let args = NodeArgs::for_tests("wired", "drive");
        let _step = stage(&mut bus, &args, &DriveConfig::default(), None).unwrap();
        bus.matches_spec("drive").unwrap();
    }
}
