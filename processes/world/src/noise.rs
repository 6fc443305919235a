//! Sensor and actuator imperfections of the simulated PICO.

use serde::{Deserialize, Serialize};

/// How imperfect the simulated robot is. `real-pico` reproduces what the seed
/// team measured on the real robot; `clean` is for algorithm tests. Every
/// value is documented in `config/README.md`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub struct NoiseModel {
    /// Half-width of the uniform range noise, metres.
    pub range_noise_m: f64,
    /// Probability per beam of a spurious "dust" return close to the sensor.
    pub dust_rate: f64,
    /// Dust returns lie between 0.01 m and this range.
    pub dust_max_m: f64,
    /// Longest range that still returns (beyond the nominal 10 m on the real PICO).
    pub max_return_m: f64,
    /// Standard deviation of each omni-wheel's scale error (drawn once per run).
    pub wheel_scale_std: f64,
    /// Extra odometry noise on x and y, standard deviation per metre travelled.
    pub odom_xy_noise: f64,
    /// Extra odometry noise on yaw, standard deviation per radian turned.
    pub odom_yaw_noise: f64,
    /// Static friction: forward commands slower than this do not move the base (m/s).
    pub stiction_x_mps: f64,
    /// Static friction sideways (m/s); the largest on the real PICO.
    pub stiction_y_mps: f64,
    /// Static friction in rotation (rad/s); the smallest on the real PICO.
    pub stiction_wz_radps: f64,
    /// Rotation dragged in by sideways motion, rad per metre driven sideways.
    pub sideways_yaw_drag: f64,
}

impl NoiseModel {
    /// The `real-pico` profile.
    pub const REAL_PICO: Self = Self {
        range_noise_m: 0.01,
        dust_rate: 0.003,
        dust_max_m: 0.1,
        max_return_m: 12.0,
        wheel_scale_std: 0.01,
        odom_xy_noise: 0.01,
        odom_yaw_noise: 0.005,
        stiction_x_mps: 0.03,
        stiction_y_mps: 0.05,
        stiction_wz_radps: 0.02,
        sideways_yaw_drag: 0.03,
    };

    /// The `clean` profile: exact sensors and actuators.
    pub const CLEAN: Self = Self {
        range_noise_m: 0.0,
        dust_rate: 0.0,
        dust_max_m: 0.1,
        max_return_m: 10.0,
        wheel_scale_std: 0.0,
        odom_xy_noise: 0.0,
        odom_yaw_noise: 0.0,
        stiction_x_mps: 0.0,
        stiction_y_mps: 0.0,
        stiction_wz_radps: 0.0,
        sideways_yaw_drag: 0.0,
    };

    /// The allowed range of every value, by name (documented in
    /// `config/README.md`): wide enough for any real robot, narrow enough
    /// that the simulator's arithmetic stays meaningful.
    pub const RANGES: [(&'static str, f64, f64); 11] = [
        ("range_noise_m", 0.0, 0.5),
        ("dust_rate", 0.0, 1.0),
        ("dust_max_m", 0.01, 10.0),
        ("max_return_m", 0.1, 100.0),
        ("wheel_scale_std", 0.0, 0.2),
        ("odom_xy_noise", 0.0, 0.5),
        ("odom_yaw_noise", 0.0, 0.5),
        ("stiction_x_mps", 0.0, 0.5),
        ("stiction_y_mps", 0.0, 0.5),
        ("stiction_wz_radps", 0.0, 1.0),
        ("sideways_yaw_drag", 0.0, 1.0),
    ];

    /// Every value as (name, value), for validation.
    pub fn values(&self) -> [(&'static str, f64); 11] {
        [
            ("range_noise_m", self.range_noise_m),
            ("dust_rate", self.dust_rate),
            ("dust_max_m", self.dust_max_m),
            ("max_return_m", self.max_return_m),
            ("wheel_scale_std", self.wheel_scale_std),
            ("odom_xy_noise", self.odom_xy_noise),
            ("odom_yaw_noise", self.odom_yaw_noise),
            ("stiction_x_mps", self.stiction_x_mps),
            ("stiction_y_mps", self.stiction_y_mps),
            ("stiction_wz_radps", self.stiction_wz_radps),
            ("sideways_yaw_drag", self.sideways_yaw_drag),
        ]
    }
}

impl Default for NoiseModel {
    fn default() -> Self {
        Self::REAL_PICO
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_range_holds_both_profiles_and_is_documented() {
        let readme = std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/README.md"),
        )
        .unwrap_or_default();
        for profile in [NoiseModel::REAL_PICO, NoiseModel::CLEAN] {
            for ((name, v), (key, lo, hi)) in profile.values().into_iter().zip(NoiseModel::RANGES) {
                assert_eq!(name, key);
                assert!((lo..=hi).contains(&v), "{name} = {v}");
                let line = format!("| `[noise]` `{name}` | {lo} to {hi} |");
                assert!(readme.contains(&line), "config/README.md lacks {line}");
            }
        }
    }
}
