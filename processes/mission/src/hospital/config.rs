//! The hospital chart's parameters.

use serde::Deserialize;

/// The hospital chart's parameters (`[hospital]` in `config/mission.toml`).
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields, default)]
pub struct HospitalConfig {
    /// Standing still this long while the localiser initialises, PICO turns.
    pub localise_wait_s: f64,
    /// Turn rate while localising, rad/s.
    pub localise_turn_radps: f32,
    /// A route point this close is passed (drive blends through it), m.
    pub pass_radius_m: f64,
    /// Cruising speed between points, m/s.
    pub cruise_mps: f32,
    /// PICO stops this far in front of a cabinet's front (its region is 0.4 m deep), m.
    pub stand_off_m: f64,
    /// PICO turns to face a cabinet this far in front of it, then docks, m.
    pub pre_stand_m: f64,
    /// Within this of that point PICO is there, m.
    pub pre_stand_reached_m: f64,
    /// Within this of it, PICO that makes no progress towards it is there
    /// too (a person or a box beside the axis holds it off), m.
    pub pre_stand_held_m: f64,
    /// Docking speed, m/s.
    pub approach_mps: f32,
    /// Facing a cabinet within this, PICO announces its arrival, rad.
    pub face_tolerance_rad: f64,
    /// How long PICO stays at a cabinet after announcing, s.
    pub announce_s: f64,
    /// How far PICO backs away from a cabinet, m.
    pub back_off_m: f64,
    /// How fast it backs away, m/s.
    pub back_off_mps: f32,
    /// It backs away for at most this long (something behind it), s.
    pub back_off_max_s: f64,
    /// Something on the way closer than this ahead blocks it, m.
    pub blocked_look_m: f32,
    /// Half-width of the way PICO needs, m.
    pub blocked_half_width_m: f32,
    /// A way blocked this long is reported blocked (well under the 30 s rule), s.
    pub blocked_wait_s: f64,
    /// No progress towards a point for this long counts as blocked, s.
    pub no_progress_s: f64,
    /// Standing still this long (outside announcing), PICO turns to the most
    /// open direction and moves a little, then plans again, s.
    pub unstick_after_s: f64,
    /// Unstick lasts this long, then PICO plans again, s.
    pub unstick_s: f64,
    /// Unstick turns to the open direction for at most this long, s.
    pub unstick_turn_s: f64,
    /// Facing it within this, Unstick moves ahead, rad.
    pub unstick_facing_rad: f64,
    /// Unstick's speed ahead, m/s.
    pub unstick_mps: f32,
    /// PICO that has moved less than this, and turned less than
    /// `still-rad`, is standing still (`unstick-after-s`), m.
    pub still_m: f64,
    /// See `still-m`, rad.
    pub still_rad: f64,
}

impl pico_harness::config::Bounded for HospitalConfig {
    fn ranges() -> Vec<pico_harness::config::Range> {
        use pico_harness::config::range;
        vec![
            range("localise-wait-s", 0.0, 60.0),
            range("localise-turn-radps", 0.0, 1.2),
            range("pass-radius-m", 0.01, 2.0),
            range("cruise-mps", 0.01, 0.5),
            range("stand-off-m", 0.0, 2.0),
            range("pre-stand-m", 0.0, 5.0),
            range("pre-stand-reached-m", 0.01, 1.0),
            range("pre-stand-held-m", 0.01, 2.0),
            range("approach-mps", 0.01, 0.5),
            range("face-tolerance-rad", 0.001, 1.0),
            range("announce-s", 0.0, 20.0),
            range("back-off-m", 0.0, 2.0),
            range("back-off-mps", 0.01, 0.5),
            range("back-off-max-s", 0.1, 25.0),
            range("blocked-look-m", 0.0, 5.0),
            range("blocked-half-width-m", 0.0, 2.0),
            range("blocked-wait-s", 0.0, 25.0),
            range("no-progress-s", 0.1, 25.0),
            range("unstick-after-s", 0.1, 25.0),
            range("unstick-s", 0.5, 25.0),
            range("unstick-turn-s", 0.0, 25.0),
            range("unstick-facing-rad", 0.001, 1.0),
            range("unstick-mps", 0.01, 0.5),
            range("still-m", 0.01, 1.0),
            range("still-rad", 0.01, 3.15),
        ]
    }
}

impl Default for HospitalConfig {
    fn default() -> Self {
        Self {
            localise_wait_s: 0.5,
            localise_turn_radps: 1.0,
            pass_radius_m: 0.35,
            cruise_mps: 0.5,
            stand_off_m: 0.27,
            pre_stand_m: 0.6,
            pre_stand_reached_m: 0.06,
            pre_stand_held_m: 0.2,
            approach_mps: 0.25,
            face_tolerance_rad: 0.04,
            announce_s: 1.0,
            back_off_m: 0.25,
            back_off_mps: 0.15,
            back_off_max_s: 4.0,
            blocked_look_m: 0.6,
            blocked_half_width_m: 0.22,
            blocked_wait_s: 2.0,
            no_progress_s: 8.0,
            unstick_after_s: 12.0,
            unstick_s: 4.0,
            unstick_turn_s: 2.5,
            unstick_facing_rad: 0.15,
            unstick_mps: 0.15,
            still_m: 0.1,
            still_rad: 0.3,
        }
    }
}
