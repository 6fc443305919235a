//! PICO's holonomic base: velocity limits, acceleration limits, static friction,
//! sideways drag, the command watchdog and wheel odometry with drift.

use pico_world::geometry::rotate;
use pico_world::{NoiseModel, Pose2, Vec2, wrap_angle};
use rand::Rng;
use rand_distr::StandardNormal;

/// Largest translational speed, m/s.
pub const MAX_SPEED_MPS: f64 = 0.5;
/// Largest rotation rate, rad/s.
pub const MAX_TURN_RADPS: f64 = 1.2;
/// Translational acceleration limit of the base, m/s².
pub const MAX_ACCEL_MPS2: f64 = 1.0;
/// Rotational acceleration limit of the base, rad/s².
pub const MAX_ALPHA_RADPS2: f64 = 3.0;
/// The base stops by itself when no fresh command arrived for this long.
pub const COMMAND_TIMEOUT_S: f64 = 0.2;
/// Distance of each omni-wheel from the centre, m.
const WHEEL_RADIUS_M: f64 = 0.2;
/// Mounting angles of the three omni-wheels.
const WHEEL_ANGLES: [f64; 3] = [
    std::f64::consts::FRAC_PI_2,
    std::f64::consts::FRAC_PI_2 + 2.0 * std::f64::consts::FRAC_PI_3,
    std::f64::consts::FRAC_PI_2 + 4.0 * std::f64::consts::FRAC_PI_3,
];

/// A robot-frame velocity.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Twist {
    /// Forward, m/s.
    pub vx: f64,
    /// Leftward, m/s.
    pub vy: f64,
    /// Counter-clockwise, rad/s.
    pub wz: f64,
}

impl Twist {
    /// The command clamped to PICO's limits (translation as a vector norm).
    pub fn limited(self) -> Self {
        let speed = self.vx.hypot(self.vy);
        let k = if speed > MAX_SPEED_MPS {
            MAX_SPEED_MPS / speed
        } else {
            1.0
        };
        Self {
            vx: self.vx * k,
            vy: self.vy * k,
            wz: self.wz.clamp(-MAX_TURN_RADPS, MAX_TURN_RADPS),
        }
    }

    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        self.vx.is_finite() && self.vy.is_finite() && self.wz.is_finite()
    }
}

fn approach(current: f64, target: f64, max_step: f64) -> f64 {
    current + (target - current).clamp(-max_step, max_step)
}

/// A draw from the standard normal distribution.
fn gaussian(rng: &mut impl Rng) -> f64 {
    rng.sample(StandardNormal)
}

/// The base's state: true velocity and odometry.
#[derive(Debug, Clone)]
pub struct Base {
    noise: NoiseModel,
    /// The velocity the base actually has.
    pub velocity: Twist,
    /// The odometry pose (relative to the start; x forward at the start).
    pub odometry: Pose2,
    wheel_scale: [f64; 3],
}

impl Base {
    /// A base at rest; the wheel scale errors are drawn once from `rng`.
    pub fn new(noise: NoiseModel, rng: &mut impl Rng) -> Self {
        let wheel_scale = [0; 3].map(|_| 1.0 + noise.wheel_scale_std * gaussian(rng));
        Self {
            noise,
            velocity: Twist::default(),
            odometry: Pose2::default(),
            wheel_scale,
        }
    }

    /// The velocity the base reaches after `dt` given the command (or `None`
    /// when the command is stale): limits, static friction, acceleration caps
    /// and the rotation sideways motion drags in.
    pub fn next_velocity(&self, command: Option<Twist>, dt: f64) -> Twist {
        let n = &self.noise;
        let target = command
            .filter(Twist::is_finite)
            .map(Twist::limited)
            .unwrap_or_default();
        // Static friction: a command below the threshold does not move that axis.
        let stick = |v: f64, th: f64| if v.abs() < th { 0.0 } else { v };
        let target = Twist {
            vx: stick(target.vx, n.stiction_x_mps),
            vy: stick(target.vy, n.stiction_y_mps),
            wz: stick(target.wz, n.stiction_wz_radps),
        };
        let v = self.velocity;
        let vx = approach(v.vx, target.vx, MAX_ACCEL_MPS2 * dt);
        let vy = approach(v.vy, target.vy, MAX_ACCEL_MPS2 * dt);
        let wz = approach(v.wz, target.wz, MAX_ALPHA_RADPS2 * dt);
        Twist {
            vx,
            vy,
            wz: wz + n.sideways_yaw_drag * vy,
        }
    }

    /// Moves `pose` with velocity `v` for `dt` (exact for constant velocity
    /// in the robot frame, to first order in the rotation).
    pub fn integrate(pose: Pose2, v: Twist, dt: f64) -> Pose2 {
        let mid_yaw = pose.yaw + 0.5 * v.wz * dt;
        let d = rotate(Vec2::new(v.vx * dt, v.vy * dt), mid_yaw);
        Pose2 {
            p: pose.p + d,
            yaw: wrap_angle(pose.yaw + v.wz * dt),
        }
    }

    /// Accepts the velocity the base moved with this tick and updates odometry
    /// from what the wheels measured: each wheel's speed scaled by its error,
    /// turned back into a body velocity, plus noise growing with the motion.
    pub fn commit(&mut self, v: Twist, dt: f64, rng: &mut impl Rng) {
        self.velocity = v;
        let wheels = WHEEL_ANGLES.map(|t| -t.sin() * v.vx + t.cos() * v.vy + WHEEL_RADIUS_M * v.wz);
        let measured = [0, 1, 2].map(|i| wheels[i] * self.wheel_scale[i]);
        let m = measured_twist(measured);
        let n = &self.noise;
        let ds = m.vx.hypot(m.vy) * dt;
        let dyaw = m.wz.abs() * dt;
        let odo = Twist {
            vx: m.vx + n.odom_xy_noise * ds * gaussian(rng) / dt,
            vy: m.vy + n.odom_xy_noise * ds * gaussian(rng) / dt,
            wz: m.wz + n.odom_yaw_noise * dyaw * gaussian(rng) / dt,
        };
        self.odometry = Self::integrate(self.odometry, odo, dt);
    }
}

/// Inverts the wheel kinematics: the body twist that gives these wheel speeds.
fn measured_twist(u: [f64; 3]) -> Twist {
    // Wheel i: u_i = -sin(t_i) vx + cos(t_i) vy + R wz, with the three t_i 120°
    // apart, so sum(u_i) = 3 R wz, sum(-sin t_i u_i) = 1.5 vx, sum(cos t_i u_i) = 1.5 vy.
    let mut vx = 0.0;
    let mut vy = 0.0;
    let mut sum = 0.0;
    for (i, t) in WHEEL_ANGLES.iter().enumerate() {
        vx += -t.sin() * u[i];
        vy += t.cos() * u[i];
        sum += u[i];
    }
    Twist {
        vx: vx / 1.5,
        vy: vy / 1.5,
        wz: sum / (3.0 * WHEEL_RADIUS_M),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn rng() -> rand_pcg::Pcg64 {
        rand_pcg::Pcg64::seed_from_u64(3)
    }

    #[test]
    fn wheel_kinematics_invert_exactly() {
        let v = Twist {
            vx: 0.3,
            vy: -0.2,
            wz: 0.7,
        };
        let u = WHEEL_ANGLES.map(|t| -t.sin() * v.vx + t.cos() * v.vy + WHEEL_RADIUS_M * v.wz);
        let back = measured_twist(u);
        assert!(
            (back.vx - v.vx).abs() < 1e-12
                && (back.vy - v.vy).abs() < 1e-12
                && (back.wz - v.wz).abs() < 1e-12
        );
    }

    #[test]
    fn limits_and_acceleration_caps_hold() {
        let base = Base::new(NoiseModel::CLEAN, &mut rng());
        let v = base.next_velocity(
            Some(Twist {
                vx: 3.0,
                vy: 4.0,
                wz: 9.0,
            }),
            1.0,
        );
        assert!((v.vx.hypot(v.vy) - MAX_SPEED_MPS).abs() < 1e-12);
        assert!((v.wz - MAX_TURN_RADPS).abs() < 1e-12);
        let v = base.next_velocity(
            Some(Twist {
                vx: 0.5,
                vy: 0.0,
                wz: 0.0,
            }),
            0.1,
        );
        assert!((v.vx - 0.1).abs() < 1e-12, "1 m/s² for 0.1 s");
    }

    #[test]
    fn static_friction_is_least_in_rotation_and_most_sideways() {
        let n = NoiseModel::REAL_PICO;
        assert!(n.stiction_wz_radps < n.stiction_x_mps && n.stiction_x_mps < n.stiction_y_mps);
        let base = Base::new(n, &mut rng());
        let slow = Twist {
            vx: 0.02,
            vy: 0.04,
            wz: 0.03,
        };
        let v = base.next_velocity(Some(slow), 1.0);
        assert_eq!((v.vx, v.vy), (0.0, 0.0));
        assert!((v.wz - 0.03).abs() < 1e-12);
    }

    #[test]
    fn a_stale_or_non_finite_command_stops_the_base() {
        let mut base = Base::new(NoiseModel::CLEAN, &mut rng());
        base.velocity = Twist {
            vx: 0.5,
            vy: 0.0,
            wz: 1.0,
        };
        let v = base.next_velocity(None, 1.0);
        assert_eq!(v, Twist::default());
        let v = base.next_velocity(
            Some(Twist {
                vx: f64::NAN,
                vy: 0.0,
                wz: 0.0,
            }),
            1.0,
        );
        assert_eq!(v, Twist::default());
    }

    #[test]
    fn clean_odometry_is_exact_and_real_pico_drifts_more_in_xy_than_yaw() {
        let drive = |noise: NoiseModel, seed: u64| {
            let mut r = rand_pcg::Pcg64::seed_from_u64(seed);
            let mut base = Base::new(noise, &mut r);
            let mut truth = Pose2::default();
            let v = Twist {
                vx: 0.4,
                vy: 0.1,
                wz: 0.3,
            };
            for _ in 0..300 {
                truth = Base::integrate(truth, v, 1.0 / 30.0);
                base.commit(v, 1.0 / 30.0, &mut r);
            }
            (truth, base.odometry)
        };
        let (truth, odo) = drive(NoiseModel::CLEAN, 1);
        assert!(truth.p.metric_distance(&odo.p) < 1e-9 && (truth.yaw - odo.yaw).abs() < 1e-9);
        // Over many seeds: relative position error exceeds relative heading error.
        let (mut pos_err, mut yaw_err) = (0.0, 0.0);
        for seed in 0..40 {
            let (t, o) = drive(NoiseModel::REAL_PICO, seed);
            pos_err += t.p.metric_distance(&o.p) / 4.0; // 10 s at 0.41 m/s ≈ 4 m
            yaw_err += wrap_angle(t.yaw - o.yaw).abs() / 3.0; // 3 rad turned
        }
        assert!(pos_err > 0.0 && yaw_err > 0.0);
        assert!(
            pos_err > yaw_err,
            "x/y odometry is worse than rotation: {pos_err} vs {yaw_err}"
        );
    }
}
