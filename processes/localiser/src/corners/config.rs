//! The `corners` variant's parameters.

use serde::Deserialize;

/// Parameters of the `corners` variant (`[corners]` in `config/localiser.toml`).
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields, default)]
pub struct CornersConfig {
    /// Half-width of the heading sweep around the predicted heading.
    pub sweep_rad: f64,
    /// Step of the heading sweep.
    pub step_rad: f64,
    /// A detected corner is matched to a map corner no farther than this.
    pub gate_m: f64,
    /// The gate while searching widely (start-up, lost).
    pub wide_gate_m: f64,
    /// An error farther than this from the median error is an outlier.
    pub inlier_m: f64,
    /// Fewest consistent corners for a correction.
    pub min_inliers: usize,
    /// Fewest consistent corners for a fix while searching widely.
    pub min_inliers_wide: usize,
    /// Detected corners farther than this are not used.
    pub max_range_m: f64,
    /// Plausibility: a correction moving the pose farther than this is rejected.
    pub max_jump_m: f64,
    /// Plausibility: a correction turning the pose more than this is rejected.
    pub max_turn_rad: f64,
    /// Share of a correction applied to the pose (1 = replace it).
    pub gain: f64,
    /// Scans in a row without a correction before the sweep widens.
    pub widen_after: u32,
    /// Scans in a row without a correction before the pose is reported lost,
    /// if PICO has also moved `lost-motion-m` or turned `lost-turn-rad` since
    /// (standing still, odometry does not drift) — or if they were all
    /// rejected fixes (what PICO sees contradicts its pose).
    pub lost_after: u32,
    /// See `lost-after`.
    pub lost_motion_m: f64,
    /// See `lost-after`.
    pub lost_turn_rad: f64,
    /// Consistent wide fixes in a row needed to (re)start tracking.
    pub fixes_to_track: u32,
    /// Check and refine corner fixes with the walls seen, and correct with the
    /// walls alone where too few corners are seen; `false` is the seed's
    /// method alone (for comparison).
    pub use_walls: bool,
}

impl pico_harness::config::Bounded for CornersConfig {
    fn ranges() -> Vec<pico_harness::config::Range> {
        use pico_harness::config::range;
        vec![
            range("sweep-rad", 0.0, 3.15),
            range("step-rad", 0.0001, 1.0),
            range("gate-m", 0.01, 5.0),
            range("wide-gate-m", 0.01, 10.0),
            range("inlier-m", 0.001, 1.0),
            range("min-inliers", 1.0, 1000.0),
            range("min-inliers-wide", 1.0, 1000.0),
            range("max-range-m", 0.1, 100.0),
            range("max-jump-m", 0.0, 10.0),
            range("max-turn-rad", 0.0, 3.15),
            range("gain", 0.0, 1.0),
            range("widen-after", 0.0, 100000.0),
            range("lost-after", 0.0, 100000.0),
            range("lost-motion-m", 0.0, 100.0),
            range("lost-turn-rad", 0.0, 100.0),
            range("fixes-to-track", 1.0, 1000.0),
        ]
    }
}

impl Default for CornersConfig {
    fn default() -> Self {
        Self {
            sweep_rad: 0.3,
            step_rad: 0.01,
            gate_m: 0.25,
            wide_gate_m: 0.5,
            inlier_m: 0.06,
            min_inliers: 3,
            min_inliers_wide: 3,
            max_range_m: 5.0,
            max_jump_m: 0.2,
            max_turn_rad: 0.12,
            gain: 0.5,
            widen_after: 15,
            lost_after: 90,
            lost_motion_m: 2.5,
            lost_turn_rad: 1.5,
            fixes_to_track: 3,
            use_walls: true,
        }
    }
}

impl CornersConfig {
    /// Checks the values, naming the first bad key.
    pub fn check(&self) -> Result<(), String> {
        let positive = [
            ("sweep-rad", self.sweep_rad),
            ("step-rad", self.step_rad),
            ("gate-m", self.gate_m),
            ("wide-gate-m", self.wide_gate_m),
            ("inlier-m", self.inlier_m),
            ("max-range-m", self.max_range_m),
            ("max-jump-m", self.max_jump_m),
            ("max-turn-rad", self.max_turn_rad),
            ("lost-motion-m", self.lost_motion_m),
            ("lost-turn-rad", self.lost_turn_rad),
        ];
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{key} = {v}: expected a positive number"));
            }
        }
        if !(self.gain > 0.0 && self.gain <= 1.0) {
            return Err(format!("gain = {}: expected 0 < gain <= 1", self.gain));
        }
        if self.min_inliers < 2 || self.min_inliers_wide < self.min_inliers {
            return Err(
                "min-inliers must be at least 2 and min-inliers-wide at least min-inliers".into(),
            );
        }
        Ok(())
    }
}
