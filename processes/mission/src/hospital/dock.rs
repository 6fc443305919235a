//! The visit of a cabinet: to the point in front of it (Approach), turned
//! to face it (FaceCabinet), docking, announcing, backing off.
//!
//! Docking: straight in to the stand point in front of a cabinet, its depth
//! taken from the laser. The pose may be some centimetres off along the
//! cabinet's axis (the referee's region is 0.4 m deep, the stand point
//! 0.27 m into it); the range to the cabinet's front straight ahead is not.

use super::{HospitalMission, Stand, State, go_to};
use crate::scan::range_ahead;
use pico_ipc_types::{ConditionedScan, DriveMode, DriveTarget, MissionEvent, MissionState, Pose};
use pico_world::{Vec2, wrap_angle};

/// The laser's depth is used only while PICO faces the cabinet this well,
/// rad.
const FACING_RAD: f64 = 0.1;
/// What the laser sees ahead is the cabinet's front only when it lies this
/// close to where the pose puts the front, m (else a person in the way, or
/// the cabinet not yet in view).
const TRUST_M: f64 = 0.2;
/// The laser's front is read over beams this far either side of PICO's
/// axis, m (the cabinet is wider).
const HALF_WIDTH_M: f32 = 0.1;
/// Within this of the stand point PICO is there, m.
const THERE_M: f64 = 0.07;

impl HospitalMission {
    /// Approach: to the point in front of the cabinet, on its axis (round
    /// what stood in the way first, if anything did).
    pub(super) fn on_approach(
        &mut self,
        pose: &Pose,
        scan: &ConditionedScan,
        here: Vec2,
        now: f64,
    ) -> DriveTarget {
        let id = self.waypoint().map_or(0, |(id, _)| id);
        self.catch_up(here, now);
        if let Some(t) = self.follow_detour(pose, scan, here, id, now) {
            return t;
        }
        let stand = self.order.stands[self.order.visiting];
        let dist = here.metric_distance(&stand.pre);
        let stuck = self.stuck(dist, now);
        if dist < self.cfg.pre_stand_reached_m || (stuck && dist < self.cfg.pre_stand_held_m) {
            let c = self.order.cabinets[self.order.visiting];
            self.chart
                .go(State::FaceCabinet, &format!("before cabinet {c}"), now);
            DriveTarget::face(stand.facing)
        } else if stuck {
            self.wait(State::Approach, "no progress towards the cabinet", now)
        } else if self.blocked_ahead(pose, scan, stand.pre).is_some() {
            self.wait(State::Approach, "the way to the cabinet is blocked", now)
        } else {
            self.follow(&[])
        }
    }

    /// FaceCabinet: turning to face the cabinet, then docking.
    pub(super) fn on_face_cabinet(&mut self, pose: &Pose, now: f64) -> DriveTarget {
        let stand = self.order.stands[self.order.visiting];
        if wrap_angle(stand.facing - pose.yaw_rad).abs() < self.cfg.face_tolerance_rad {
            self.start_leg(now);
            let c = self.order.cabinets[self.order.visiting];
            self.chart
                .go(State::Dock, &format!("facing cabinet {c}"), now);
        }
        DriveTarget::face(stand.facing)
    }

    /// Announce: staying a moment after announcing, then backing off.
    pub(super) fn on_announce(&mut self, here: Vec2, now: f64) -> DriveTarget {
        if self.chart.in_state_s(now) >= self.cfg.announce_s {
            self.back_from = here;
            self.order.visiting += 1;
            self.ways.tried_all = 0;
            self.visited_last = true;
            self.chart.go(State::BackOff, "announced the arrival", now);
        }
        DriveTarget::with_mode(DriveMode::Idle)
    }

    /// BackOff: straight back from the cabinet, then on.
    pub(super) fn on_back_off(&mut self, here: Vec2, now: f64) -> DriveTarget {
        if here.metric_distance(&self.back_from) >= self.cfg.back_off_m
            || self.chart.in_state_s(now) > self.cfg.back_off_max_s
        {
            self.after_back_off(now)
        } else {
            DriveTarget::velocity(-self.cfg.back_off_mps, 0.0, 0.0)
        }
    }

    /// Where PICO stops in front of the cabinet being visited: the stand
    /// point, moved along the cabinet's axis by what the laser says the pose
    /// has wrong.
    pub(super) fn dock_point(&self, stand: &Stand, pose: &Pose, scan: &ConditionedScan) -> Vec2 {
        let here = Vec2::new(pose.x_m, pose.y_m);
        let off = wrap_angle(stand.facing - pose.yaw_rad);
        if off.abs() > FACING_RAD {
            return stand.point;
        }
        let Some(front) = range_ahead(scan, HALF_WIDTH_M) else {
            return stand.point;
        };
        let out = Vec2::new(-stand.facing.cos(), -stand.facing.sin());
        let by_pose = self.cfg.stand_off_m + (here - stand.point).dot(&out);
        let by_laser = f64::from(front) * off.cos();
        if (by_laser - by_pose).abs() > TRUST_M {
            return stand.point;
        }
        stand.point + out * (by_pose - by_laser)
    }

    /// Dock: straight in, facing the cabinet, without the potential field;
    /// there (and facing it), PICO announces its arrival; stuck short of it,
    /// it backs off to try again.
    pub(super) fn on_dock(
        &mut self,
        pose: &Pose,
        scan: &ConditionedScan,
        now: f64,
        snapshot: &mut Option<u32>,
    ) -> DriveTarget {
        let here = Vec2::new(pose.x_m, pose.y_m);
        let stand = self.order.stands[self.order.visiting];
        let point = self.dock_point(&stand, pose, scan);
        let dist = here.metric_distance(&point);
        let off = wrap_angle(stand.facing - pose.yaw_rad).abs();
        let stuck = self.stuck(dist, now);
        let there = dist < THERE_M || (stuck && dist < 0.1);
        if there && off < self.cfg.face_tolerance_rad {
            let c = self.order.cabinets[self.order.visiting];
            let text = pico_ipc_types::arrival_sentence(c);
            self.chart.said.push(MissionState::announce(
                MissionEvent::ArrivedAtCabinet,
                c,
                &text,
            ));
            *snapshot = Some(c);
            self.chart
                .go(State::Announce, &format!("in front of cabinet {c}"), now);
            DriveTarget::with_mode(DriveMode::Idle)
        } else if there {
            DriveTarget::face(stand.facing)
        } else if stuck {
            self.back_from = here;
            self.chart.go(
                State::BackOff,
                "cannot reach the cabinet's front; backing off to retry",
                now,
            );
            DriveTarget::with_mode(DriveMode::Halt)
        } else {
            go_to(point, self.cfg.approach_mps, false)
        }
    }
}
