//! Drive's parameters (`config/drive.toml`), with their documented ranges.

use crate::follow;
use serde::Deserialize;

/// Drive's parameters (`config/drive.toml`).
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields, default)]
pub struct DriveConfig {
    /// Top translational speed (never above PICO's 0.5 m/s).
    pub max_speed_mps: f64,
    /// Top rotation rate (never above PICO's 1.2 rad/s).
    pub max_turn_radps: f64,
    /// Translational acceleration limit.
    pub max_accel_mps2: f64,
    /// Rotational acceleration limit.
    pub max_alpha_radps2: f64,
    /// Jerk limit, translation (m/s³) — the S-curve.
    pub max_jerk_mps3: f64,
    /// Jerk limit, rotation (rad/s³).
    pub max_jerk_radps3: f64,
    /// A goal farther off the heading than this is turned to before driving.
    pub turn_first_rad: f64,
    /// Heading correction gain while driving (rad/s per rad).
    pub heading_gain: f64,
    /// A GoTo goal closer than this is reached.
    pub goal_tolerance_m: f64,
    /// Points within this distance of the footprint repel.
    pub field_region_m: f32,
    /// Strength of the repulsion.
    pub field_gain: f32,
    /// Largest velocity the repulsion adds, m/s.
    pub field_max_mps: f32,
    /// A point this close to the footprint in the direction of motion stops it.
    pub stop_margin_m: f32,
    /// Static friction the base must overcome, forward (m/s): smaller non-zero
    /// commands are raised to it, as the seed's Drivecontrol did with the
    /// friction it measured on the real PICO.
    pub min_speed_x_mps: f64,
    /// Static friction sideways (m/s).
    pub min_speed_y_mps: f64,
    /// Static friction in rotation (rad/s).
    pub min_turn_radps: f64,
    /// Speed at which PICO backs off from a point that blocks a turn, m/s.
    pub back_off_mps: f64,
    /// Recovery: rotation rate of the turn in place.
    pub recovery_turn_radps: f64,
    /// Recovery: how long the turn lasts, s.
    pub recovery_s: f64,
    /// Recovery: the turn needs this clearance around the footprint, m.
    pub recovery_clearance_m: f32,
    /// Recovery: speed of a slide, m/s.
    pub recovery_mps: f64,
    /// Held back by the footprint stop this long while asked to move, drive
    /// starts a recovery motion itself, s.
    pub held_recovery_s: f64,
    /// Route following: how far along the route PICO aims, m.
    pub lookahead_m: f64,
    /// Route following: the room a cut corner keeps from what is seen, m.
    pub follow_clearance_m: f32,
    /// Route following: below this room beside the footprint PICO slows, m.
    pub slow_within_m: f32,
    /// Route following: the share of the top speed kept with no room beside
    /// the footprint.
    pub slow_share: f64,
    /// Route following: top speed of a motion outside the laser's view, m/s.
    pub blind_mps: f64,
    /// Route following: a motion farther off the heading than this is
    /// outside the laser's view (which covers ±2 rad), rad.
    pub view_rad: f64,
    /// Route following: speed through a corner that turns back on itself, m/s.
    pub hairpin_mps: f64,
    /// Route following: within this of the end PICO turns to the heading
    /// asked for there, m.
    pub face_within_m: f64,
}

impl pico_harness::config::Bounded for DriveConfig {
    fn ranges() -> Vec<pico_harness::config::Range> {
        use pico_harness::config::range;
        vec![
            range("max-speed-mps", 0.01, 0.5),
            range("max-turn-radps", 0.01, 1.2),
            range("max-accel-mps2", 0.01, 10.0),
            range("max-alpha-radps2", 0.01, 30.0),
            range("max-jerk-mps3", 0.01, 100.0),
            range("max-jerk-radps3", 0.01, 300.0),
            range("turn-first-rad", 0.0, 3.15),
            range("heading-gain", 0.0, 20.0),
            range("goal-tolerance-m", 0.001, 1.0),
            range("field-region-m", 0.0, 2.0),
            range("field-gain", 0.0, 10.0),
            range("field-max-mps", 0.0, 0.5),
            range("stop-margin-m", 0.0, 0.5),
            range("min-speed-x-mps", 0.0, 0.5),
            range("min-speed-y-mps", 0.0, 0.5),
            range("min-turn-radps", 0.0, 1.2),
            range("back-off-mps", 0.0, 0.5),
            range("recovery-turn-radps", 0.0, 1.2),
            range("recovery-s", 0.0, 30.0),
            range("recovery-clearance-m", 0.0, 2.0),
            range("recovery-mps", 0.0, 0.5),
            range("held-recovery-s", 0.1, 25.0),
            range("lookahead-m", 0.05, 3.0),
            range("follow-clearance-m", 0.0, 1.0),
            range("slow-within-m", 0.01, 2.0),
            range("slow-share", 0.05, 1.0),
            range("blind-mps", 0.0, 0.5),
            range("view-rad", 0.0, 3.15),
            range("hairpin-mps", 0.0, 0.5),
            range("face-within-m", 0.0, 5.0),
        ]
    }
}

impl Default for DriveConfig {
    fn default() -> Self {
        Self {
            max_speed_mps: 0.5,
            max_turn_radps: 1.2,
            max_accel_mps2: 0.8,
            max_alpha_radps2: 2.5,
            max_jerk_mps3: 4.0,
            max_jerk_radps3: 12.0,
            turn_first_rad: 0.5,
            heading_gain: 1.5,
            goal_tolerance_m: 0.05,
            field_region_m: 0.3,
            field_gain: 0.3,
            field_max_mps: 0.2,
            stop_margin_m: 0.015,
            min_speed_x_mps: 0.035,
            min_speed_y_mps: 0.055,
            min_turn_radps: 0.025,
            back_off_mps: 0.06,
            recovery_turn_radps: 0.4,
            recovery_s: 3.0,
            recovery_clearance_m: 0.1,
            recovery_mps: 0.08,
            held_recovery_s: 5.0,
            lookahead_m: 0.6,
            follow_clearance_m: 0.05,
            slow_within_m: 0.2,
            slow_share: 0.45,
            blind_mps: 0.1,
            view_rad: 1.75,
            hairpin_mps: 0.12,
            face_within_m: 1.0,
        }
    }
}

impl DriveConfig {
    /// The parameters route following uses.
    pub fn follow_limits(&self) -> follow::FollowLimits {
        follow::FollowLimits {
            lookahead_m: self.lookahead_m,
            clearance_m: self.follow_clearance_m,
            slow_within_m: self.slow_within_m,
            slow_share: self.slow_share,
            blind_mps: self.blind_mps,
            view_rad: self.view_rad,
            hairpin_mps: self.hairpin_mps,
            goal_tolerance_m: self.goal_tolerance_m,
            face_within_m: self.face_within_m,
        }
    }
}

#[cfg(test)]
mod range_tests {
    #[test]
    fn every_number_has_a_range() {
        let gaps = pico_harness::config::range_gaps::<super::DriveConfig>();
        assert!(gaps.is_empty(), "{gaps:#?}");
    }
}
