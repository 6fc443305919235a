//! The `particles` variant's parameters.

use serde::Deserialize;

/// Parameters of the `particles` variant (`[particles]` in `config/localiser.toml`).
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields, default)]
pub struct ParticlesConfig {
    /// Particles while tracking.
    pub particles: usize,
    /// Particles during global initialisation (thinned once converged).
    pub init_particles: usize,
    /// Every n-th beam is used.
    pub beam_step: usize,
    /// Standard deviation of a beam end's distance to the wall, m.
    pub hit_sigma_m: f64,
    /// Weight of the uniform floor in the beam model (0..1).
    pub z_rand: f64,
    /// Distances beyond this count as this (the field's cap), m.
    pub max_dist_m: f64,
    /// Motion noise: metres of position noise per metre driven.
    pub noise_xy_per_m: f64,
    /// Motion noise: radians of heading noise per radian turned.
    pub noise_yaw_per_rad: f64,
    /// Motion noise: radians of heading noise per metre driven.
    pub noise_yaw_per_m: f64,
    /// Fixed jitter per update (keeps the cloud alive when standing), m and rad.
    pub jitter_m: f64,
    /// Fixed heading jitter per update, rad.
    pub jitter_rad: f64,
    /// Resample when the effective sample size falls below this share.
    pub resample_below: f64,
    /// Recovery: smoothing of the long-term likelihood average.
    pub alpha_slow: f64,
    /// Recovery: smoothing of the short-term likelihood average.
    pub alpha_fast: f64,
    /// Recovery: a tracked cloud gets random particles only when the
    /// short-term likelihood falls below this share of the long-term one.
    pub collapse_ratio: f64,
    /// The cloud counts as converged within this position spread, m.
    pub converged_m: f64,
    /// … and this heading spread, rad.
    pub converged_rad: f64,
    /// A tracked cloud spreading beyond this is lost, m.
    pub lost_m: f64,
    /// Scans in a row the cloud must be converged before it is tracked.
    pub converged_scans: u32,
}

impl pico_harness::config::Bounded for ParticlesConfig {
    fn ranges() -> Vec<pico_harness::config::Range> {
        use pico_harness::config::range;
        vec![
            range("particles", 10.0, 100000.0),
            range("init-particles", 10.0, 1000000.0),
            range("beam-step", 1.0, 1000.0),
            range("hit-sigma-m", 0.001, 1.0),
            range("z-rand", 0.0, 1.0),
            range("max-dist-m", 0.01, 10.0),
            range("noise-xy-per-m", 0.0, 1.0),
            range("noise-yaw-per-rad", 0.0, 1.0),
            range("noise-yaw-per-m", 0.0, 1.0),
            range("jitter-m", 0.0, 1.0),
            range("jitter-rad", 0.0, 1.0),
            range("resample-below", 0.0, 1.0),
            range("alpha-slow", 0.0, 1.0),
            range("alpha-fast", 0.0, 1.0),
            range("collapse-ratio", 0.0, 1.0),
            range("converged-m", 0.001, 10.0),
            range("converged-rad", 0.001, 3.15),
            range("lost-m", 0.001, 10.0),
            range("converged-scans", 1.0, 10000.0),
        ]
    }
}

impl Default for ParticlesConfig {
    fn default() -> Self {
        Self {
            particles: 400,
            init_particles: 4000,
            beam_step: 20,
            hit_sigma_m: 0.04,
            z_rand: 0.1,
            max_dist_m: 0.5,
            noise_xy_per_m: 0.05,
            noise_yaw_per_rad: 0.05,
            noise_yaw_per_m: 0.03,
            jitter_m: 0.002,
            jitter_rad: 0.002,
            resample_below: 0.5,
            alpha_slow: 0.001,
            alpha_fast: 0.1,
            collapse_ratio: 0.2,
            converged_m: 0.08,
            converged_rad: 0.08,
            lost_m: 0.3,
            converged_scans: 5,
        }
    }
}

impl ParticlesConfig {
    /// Checks the values, naming the first bad key.
    pub fn check(&self) -> Result<(), String> {
        if self.particles < 10 || self.init_particles < self.particles {
            return Err(
                "particles must be at least 10 and init-particles at least particles".into(),
            );
        }
        if self.beam_step == 0 {
            return Err("beam-step must be at least 1".into());
        }
        for (key, v) in [
            ("hit-sigma-m", self.hit_sigma_m),
            ("max-dist-m", self.max_dist_m),
            ("converged-m", self.converged_m),
            ("converged-rad", self.converged_rad),
            ("lost-m", self.lost_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{key} = {v}: expected a positive number"));
            }
        }
        if !(0.0..1.0).contains(&self.z_rand) {
            return Err(format!(
                "z-rand = {}: expected 0 <= z-rand < 1",
                self.z_rand
            ));
        }
        Ok(())
    }
}
