//! Jerk-limited (S-curve) velocity changes, the seed's "Drive" and "Drive
//! distance": velocity changes ramp the acceleration up and down at a bounded
//! jerk, so PICO does not slip.

/// Below this remaining distance (m or rad) "drive distance" is done.
const DEADBAND: f64 = 0.002;
/// Over the last centimetres the approach speed is this gain times the distance, 1/s.
const FINAL_GAIN: f64 = 2.0;

/// One axis of jerk-limited motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SCurve {
    /// Largest speed.
    pub v_max: f64,
    /// Largest acceleration.
    pub a_max: f64,
    /// Largest jerk.
    pub j_max: f64,
    /// Current velocity.
    pub v: f64,
    /// Current acceleration.
    pub a: f64,
}

impl SCurve {
    /// An axis at rest with the given limits.
    pub fn new(v_max: f64, a_max: f64, j_max: f64) -> Self {
        Self {
            v_max,
            a_max,
            j_max,
            v: 0.0,
            a: 0.0,
        }
    }

    /// "Drive": moves the velocity towards `target` for `dt` without exceeding
    /// the limits; returns the new velocity.
    pub fn drive(&mut self, target: f64, dt: f64) -> f64 {
        let target = target.clamp(-self.v_max, self.v_max);
        let dv = target - self.v;
        // The acceleration from which ramping down at the jerk limit lands
        // exactly on the target (time-optimal under a jerk limit).
        let want_a = (2.0 * self.j_max * dv.abs())
            .sqrt()
            .min(self.a_max)
            .copysign(dv);
        let jstep = self.j_max * dt;
        self.a += (want_a - self.a).clamp(-jstep, jstep);
        let v_next = self.v + self.a * dt;
        // Never overshoot the target: land on it and stop accelerating.
        if (dv >= 0.0 && v_next >= target) || (dv <= 0.0 && v_next <= target) {
            self.v = target;
            self.a = 0.0;
        } else {
            self.v = v_next.clamp(-self.v_max, self.v_max);
        }
        self.v
    }

    /// Stops the axis at once (a hard stop, not an S-curve).
    pub fn halt(&mut self) {
        self.v = 0.0;
        self.a = 0.0;
    }

    /// "Drive distance": the velocity to command with `remaining` distance to
    /// go, so the axis arrives and stops; feed it to [`SCurve::drive`].
    pub fn approach_speed(&self, remaining: f64) -> f64 {
        let d = remaining.abs();
        if d < DEADBAND {
            return 0.0;
        }
        // Decelerate at half the limit to leave room for the jerk ramps, and
        // close in linearly over the last centimetres.
        let v = (self.a_max * d).sqrt().min(FINAL_GAIN * d).min(self.v_max);
        v.copysign(remaining)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 1.0 / 30.0;

    #[test]
    fn velocity_acceleration_and_jerk_stay_bounded() {
        let mut s = SCurve::new(0.5, 0.8, 4.0);
        let (mut last_v, mut last_a) = (0.0, 0.0);
        for k in 0..300 {
            let target = if k < 100 {
                0.5
            } else if k < 200 {
                -0.3
            } else {
                0.0
            };
            let v = s.drive(target, DT);
            let a = (v - last_v) / DT;
            assert!(v.abs() <= 0.5 + 1e-12, "v {v}");
            assert!(a.abs() <= 0.8 + 1e-9, "a {a} at {k}");
            // The snap onto the target may cut an acceleration short; otherwise
            // the acceleration changes at most by the jerk limit per tick.
            if s.a != 0.0 && last_a != 0.0 {
                assert!(((a - last_a) / DT).abs() <= 4.0 + 1e-6, "jerk at {k}");
            }
            last_v = v;
            last_a = a;
        }
        assert_eq!(s.v, 0.0);
    }

    #[test]
    fn drive_distance_ends_within_a_centimetre() {
        for d in [0.05, 0.3, 1.0, 2.5, -0.7] {
            let mut s = SCurve::new(0.5, 0.8, 4.0);
            let mut x = 0.0;
            for _ in 0..600 {
                let v = s.drive(s.approach_speed(d - x), DT);
                x += v * DT;
            }
            assert!((x - d).abs() < 0.01, "{d}: ended at {x}");
            assert!(s.v.abs() < 1e-6);
        }
    }

    #[test]
    fn drive_angle_ends_within_a_hundredth_of_a_radian() {
        for a in [0.1, 1.5, 3.0, -2.0] {
            let mut s = SCurve::new(1.2, 2.0, 8.0);
            let mut yaw = 0.0;
            for _ in 0..600 {
                yaw += s.drive(s.approach_speed(a - yaw), DT) * DT;
            }
            assert!((yaw - a).abs() < 0.01, "{a}: ended at {yaw}");
        }
    }
}
