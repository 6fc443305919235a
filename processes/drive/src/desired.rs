//! What the mission's target asks of drive, mode by mode, before the
//! safety layers (field, S-curves, footprint stop) apply.

use crate::{Drive, StepNotes, follow, goal_in_robot_frame};
use pico_ipc_types::{Beam, DriveMode, DriveTarget, Pose};
use pico_world::{Pose2, Vec2, wrap_angle};

impl Drive {
    pub(crate) fn desired(
        &self,
        target: &DriveTarget,
        pose: Option<&Pose>,
        beams: &[Beam],
        notes: &mut StepNotes,
    ) -> (f64, f64, f64) {
        let cfg = &self.cfg;
        let cap = if target.max_speed_mps > 0.0 {
            (target.max_speed_mps as f64).min(cfg.max_speed_mps)
        } else {
            cfg.max_speed_mps
        };
        match target.mode() {
            Ok(DriveMode::Velocity) => (
                target.vx_mps as f64,
                target.vy_mps as f64,
                target.wz_radps as f64,
            ),
            Ok(DriveMode::GoTo) => {
                let Some(pose) = pose else {
                    return (0.0, 0.0, 0.0);
                };
                let (lx, ly) = goal_in_robot_frame(pose, target.x_m, target.y_m);
                let dist = lx.hypot(ly);
                if dist < cfg.goal_tolerance_m {
                    notes.arrived = true;
                    return (0.0, 0.0, 0.0);
                }
                let bearing = ly.atan2(lx);
                let wz = self
                    .wz
                    .approach_speed(bearing)
                    .clamp(-cfg.max_turn_radps, cfg.max_turn_radps);
                if bearing.abs() > cfg.turn_first_rad && dist > 0.15 {
                    // Rotate towards the next point, then drive (the seed's two states).
                    return (0.0, 0.0, wz);
                }
                let speed = self.vx.approach_speed(dist).min(cap);
                // Holonomic: aim straight at the goal, heading corrected meanwhile.
                (
                    speed * lx / dist,
                    speed * ly / dist,
                    (cfg.heading_gain * bearing).clamp(-cfg.max_turn_radps, cfg.max_turn_radps),
                )
            }
            Ok(DriveMode::Follow) => {
                let Some(pose) = pose else {
                    return (0.0, 0.0, 0.0);
                };
                let points: Vec<Vec2> = target
                    .path()
                    .iter()
                    .map(|p| Vec2::new(f64::from(p[0]), f64::from(p[1])))
                    .chain([Vec2::new(target.x_m, target.y_m)])
                    .collect();
                let r = follow::follow(
                    &cfg.follow_limits(),
                    &Pose2::new(pose.x_m, pose.y_m, pose.yaw_rad),
                    &points,
                    (target.face_at_end != 0).then_some(target.yaw_rad),
                    (beams, &self.movers),
                    cap,
                    (&self.vx, &self.wz),
                );
                notes.arrived = r.arrived;
                (r.vx, r.vy, r.wz)
            }
            Ok(DriveMode::Face) => {
                let Some(pose) = pose else {
                    return (0.0, 0.0, 0.0);
                };
                let err = wrap_angle(target.yaw_rad - pose.yaw_rad);
                if err.abs() < 0.01 {
                    notes.arrived = true;
                }
                (0.0, 0.0, self.wz.approach_speed(err))
            }
            Ok(DriveMode::Idle | DriveMode::Halt) | Err(_) => (0.0, 0.0, 0.0),
        }
    }
}
