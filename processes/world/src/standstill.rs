//! The no-stall watch: how long PICO has stood still, from odometry and
//! the sim time alone. The supervisor judges the 30-second rule with it and
//! drive, which alone commands the base, starts its recovery motion with the
//! same judgement on the same samples, so that in lockstep the motion comes
//! at the same tick in every run.

/// What the no-stall watch concludes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stall {
    /// Standing still past the warning threshold (seconds so far).
    Warn(f64),
    /// Still standing past the escalation threshold (seconds so far); repeated
    /// every `REESCALATE_S` while it lasts.
    Escalate(f64),
    /// Moving again.
    Cleared,
}

/// While the robot keeps standing, the escalation repeats this often.
pub const REESCALATE_S: f64 = 4.0;
/// Moving less than this from where the standstill began is standing still.
const STILL_M: f64 = 0.02;
/// Turning less than this is standing still.
const STILL_RAD: f64 = 0.05;

/// Watches odometry for the 30-second rule, in sim time.
#[derive(Debug, Clone)]
pub struct StandstillWatch {
    warn_s: f64,
    escalate_s: f64,
    anchor: Option<(f64, f64, f64, f64)>,
    warned: bool,
    next_escalation_s: f64,
}

impl StandstillWatch {
    /// Warn after `warn_s`, escalate after `escalate_s` of standing still.
    pub fn new(warn_s: f64, escalate_s: f64) -> Self {
        Self {
            warn_s,
            escalate_s,
            anchor: None,
            warned: false,
            next_escalation_s: escalate_s,
        }
    }

    /// How long the robot has stood still at sim time `t_s`.
    pub fn still_for(&self, t_s: f64) -> f64 {
        self.anchor.map_or(0.0, |a| t_s - a.3)
    }

    /// Observes the odometry pose at sim time `t_s`.
    pub fn observe(&mut self, x: f64, y: f64, yaw: f64, t_s: f64) -> Option<Stall> {
        let Some((ax, ay, ayaw, at)) = self.anchor else {
            self.anchor = Some((x, y, yaw, t_s));
            return None;
        };
        let turned = crate::wrap_angle(yaw - ayaw).abs();
        if (x - ax).hypot(y - ay) > STILL_M || turned > STILL_RAD || t_s < at {
            self.anchor = Some((x, y, yaw, t_s));
            let was = self.warned;
            self.warned = false;
            self.next_escalation_s = self.escalate_s;
            return was.then_some(Stall::Cleared);
        }
        let still = t_s - at;
        if still >= self.next_escalation_s {
            self.warned = true;
            self.next_escalation_s += REESCALATE_S;
            return Some(Stall::Escalate(still));
        }
        if still >= self.warn_s && !self.warned {
            self.warned = true;
            return Some(Stall::Warn(still));
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_watch_warns_escalates_repeats_and_clears() {
        let mut w = StandstillWatch::new(15.0, 20.0);
        let mut events = Vec::new();
        for k in 0..=900 {
            let t = k as f64 / 30.0;
            if let Some(e) = w.observe(1.0, 2.0, 0.5, t) {
                events.push((k, e));
            }
        }
        assert_eq!(events.len(), 4, "{events:?}");
        assert!(matches!(events[0], (450, Stall::Warn(_))));
        assert!(matches!(events[1], (600, Stall::Escalate(_))));
        assert!(matches!(events[2].1, Stall::Escalate(s) if (s - 24.0).abs() < 0.05));
        assert_eq!(w.observe(1.5, 2.0, 0.5, 30.1), Some(Stall::Cleared));
        assert_eq!(w.observe(1.5, 2.0, 0.5, 31.0), None);
    }

    #[test]
    fn rotating_in_place_is_not_standing_still() {
        let mut w = StandstillWatch::new(15.0, 20.0);
        for k in 0..1200 {
            let t = k as f64 / 30.0;
            assert_eq!(w.observe(1.0, 2.0, 0.3 * t, t), None);
        }
    }
}
