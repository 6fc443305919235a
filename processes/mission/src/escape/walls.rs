//! The escape chart's fallback, the seed's wall follower: ahead to a wall,
//! turned so it is on the right, along it, left at corners, and right into
//! an opening, which is then passed as a doorway.

use super::{EscapeMission, State, dist};
use crate::scan::{point_towards, range_towards};
use pico_ipc_types::{ConditionedScan, DriveTarget, Pose};
use pico_world::wrap_angle;
use std::f64::consts::FRAC_PI_2;

impl EscapeMission {
    /// FindWall: straight ahead until a wall is near, then turning it to
    /// the right.
    pub(super) fn find_wall(&mut self, pose: &Pose, front: f32, t_s: f64) -> DriveTarget {
        if front < self.cfg.front_stop_m {
            self.goal_yaw = wrap_angle(pose.yaw_rad + FRAC_PI_2);
            self.chart.go(
                State::AlignWall,
                "a wall ahead: turning to keep it on the right",
                t_s,
            );
            DriveTarget::face(self.goal_yaw)
        } else {
            DriveTarget::velocity(self.cfg.follow_speed_mps, 0.0, 0.0)
        }
    }

    /// AlignWall and Corner: turning to the goal heading, then following.
    pub(super) fn align_wall(&mut self, pose: &Pose, t_s: f64) -> DriveTarget {
        if wrap_angle(self.goal_yaw - pose.yaw_rad).abs() < 0.03 {
            self.chart
                .go(State::Follow, "the wall is on the right", t_s);
        }
        DriveTarget::face(self.goal_yaw)
    }

    /// PastPost: straight on until clear of the door post, then turning
    /// right into the opening.
    pub(super) fn past_post(&mut self, pose: &Pose, t_s: f64) -> DriveTarget {
        if dist((pose.x_m, pose.y_m), self.mark) > 0.35 {
            self.goal_yaw = wrap_angle(pose.yaw_rad - FRAC_PI_2);
            self.chart.go(
                State::IntoGap,
                "past the door post: turning right into the opening",
                t_s,
            );
            DriveTarget::face(self.goal_yaw)
        } else {
            DriveTarget::velocity(self.cfg.follow_speed_mps, 0.0, 0.0)
        }
    }

    /// IntoGap: turning right; once facing into the opening, passing it as a
    /// doorway, its plane where the wall ran (the follow distance ahead),
    /// centred between its posts once the gap between them is seen.
    pub(super) fn turn_into_gap(&mut self, pose: &Pose, t_s: f64) -> DriveTarget {
        if wrap_angle(self.goal_yaw - pose.yaw_rad).abs() < 0.03 {
            self.open_ticks = 0;
            let n = (self.goal_yaw.cos(), self.goal_yaw.sin());
            let d = f64::from(self.cfg.follow_distance_m);
            self.passage = Some(((pose.x_m + n.0 * d, pose.y_m + n.1 * d), n));
            self.chart
                .go(State::Through, "facing into the opening: through it", t_s);
        }
        DriveTarget::face(self.goal_yaw)
    }

    /// Follow: along the wall on the right at the follow distance; left at
    /// something ahead, and past the post into an opening on the right.
    pub(super) fn follow(
        &mut self,
        pose: &Pose,
        scan: &ConditionedScan,
        front: f32,
        t_s: f64,
    ) -> DriveTarget {
        let cfg = &self.cfg;
        let right = range_towards(scan, -FRAC_PI_2 as f32, 0.05);
        if front < cfg.front_stop_m {
            self.goal_yaw = wrap_angle(pose.yaw_rad + FRAC_PI_2);
            self.chart
                .go(State::Corner, "something ahead: turning left", t_s);
            return DriveTarget::face(self.goal_yaw);
        }
        if right > cfg.opening_m {
            self.open_ticks += 1;
            if self.open_ticks >= 3 {
                self.mark = (pose.x_m, pose.y_m);
                self.chart
                    .go(State::PastPost, "an opening on the right", t_s);
            }
            // The wall has ended: straight on, no steering towards the opening.
            return DriveTarget::velocity(cfg.follow_speed_mps, 0.0, 0.0);
        }
        self.open_ticks = 0;
        if right > cfg.follow_distance_m + 0.3 {
            // The wall recedes (an opening begins): hold the course.
            return DriveTarget::velocity(cfg.follow_speed_mps, 0.0, 0.0);
        }
        // Parallel to the wall: the line through the right wall ahead and
        // behind — unless the point ahead lies beyond the wall (an opening
        // begins there): then hold the course, or PICO would turn into the
        // opening's far post before the beam to the right sees it.
        let wz = match (point_towards(scan, -1.2), point_towards(scan, -1.9)) {
            (Some(p1), _) if -p1.1 > cfg.follow_distance_m + 0.3 => 0.0,
            (Some(p1), Some(p2)) => {
                let angle = (p1.1 - p2.1).atan2(p1.0 - p2.0);
                (1.5 * angle).clamp(-0.6, 0.6)
            }
            _ => 0.0,
        };
        let err = if right.is_finite() {
            right - cfg.follow_distance_m
        } else {
            0.0
        };
        let vy = (-1.2 * err).clamp(-0.15, 0.15);
        DriveTarget::velocity(cfg.follow_speed_mps, vy, wz)
    }
}
