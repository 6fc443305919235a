//! Where PICO was lately, and what drive sent it: the way it came (a
//! recovery motion backs out along it), and whether the base moved for the
//! last command (when it did not, something the laser does not see holds
//! PICO).

use pico_ipc_types::Pose;
use pico_world::{Pose2, Vec2, wrap_angle};
use std::collections::VecDeque;

/// Moved less than this in a tick, PICO did not move, m.
const STILL_M: f64 = 1e-3;
/// Turned less than this in a tick, PICO did not turn, rad.
const STILL_RAD: f64 = 2e-3;

/// How far back along its own trail PICO looks for the way it came, m.
const TRAIL_BACK_M: f64 = 0.15;
/// The trail keeps positions this far apart, m.
const TRAIL_SPACING_M: f64 = 0.03;
/// How many positions the trail keeps.
const TRAIL_LEN: usize = 32;

/// PICO's trail (map frame), newest last, and the pose and the command of
/// the tick before.
#[derive(Debug, Clone, Default)]
pub(crate) struct Trail {
    points: VecDeque<Vec2>,
    last: Option<(Pose2, (f64, f64, f64))>,
}

impl Trail {
    /// The robot-frame direction back to where PICO was [`TRAIL_BACK_M`]
    /// ago, if it has come that far.
    pub(crate) fn came_from(&self) -> Option<(f64, f64)> {
        let (pose, _) = self.last?;
        let back = self
            .points
            .iter()
            .rev()
            .find(|p| p.metric_distance(&pose.p) >= TRAIL_BACK_M)?;
        let l = pose.to_local(*back);
        let n = l.norm();
        (n > 1e-6).then(|| (l.x / n, l.y / n))
    }

    /// Remembers where PICO is; whether the base refused the last command
    /// (it asked for motion and PICO did not move at all over the `dt` s
    /// since: a contact the laser does not see, behind it). Only a command
    /// that would have moved PICO at least twice as far as "not at all" is
    /// judged: the first ticks of a turn ramping up from rest turn PICO
    /// less than that, and were taken for a refusal (hallway seed 144:
    /// every recovery motion banned in turn, PICO still for 30 s).
    pub(crate) fn observe(&mut self, pose: Option<&Pose>, dt: f64) -> bool {
        let Some(p) = pose else {
            self.last = None;
            return false;
        };
        let now = Pose2::new(p.x_m, p.y_m, p.yaw_rad);
        let refused = self.last.is_some_and(|(before, (vx, vy, w))| {
            let asked = vx.hypot(vy) * dt >= 2.0 * STILL_M || w.abs() * dt >= 2.0 * STILL_RAD;
            asked
                && before.p.metric_distance(&now.p) < STILL_M
                && wrap_angle(now.yaw - before.yaw).abs() < STILL_RAD
        });
        if self
            .points
            .back()
            .is_none_or(|q| q.metric_distance(&now.p) > TRAIL_SPACING_M)
        {
            self.points.push_back(now.p);
            if self.points.len() > TRAIL_LEN {
                self.points.pop_front();
            }
        }
        let cmd = self.last.map_or((0.0, 0.0, 0.0), |(_, c)| c);
        self.last = Some((now, cmd));
        refused
    }

    /// The command sent this tick (robot frame), judged on the next.
    pub(crate) fn sent(&mut self, cmd: (f64, f64, f64)) {
        if let Some((p, _)) = self.last {
            self.last = Some((p, cmd));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_turn_ramping_up_from_rest_is_not_taken_for_the_base_refusing_it() {
        // Hallway seed 144: wedged in the 0.55 m passage, the one turn the
        // stops allowed was a recovery turn, ramping up from rest; its first
        // ticks turned PICO by less than "not at all", were taken for the base
        // refusing it (a contact behind), the turn was banned, and PICO stood
        // still 30 s. A base doing what drive sends a tick late (as the
        // simulator's, and a real one, lag) is judged to turn.
        let mut d = Trail::default();
        let dt = 1.0 / 30.0;
        let (mut yaw, mut sent) = (0.0f64, 0.0f64);
        for (tick, w) in [0.025, 0.04, 0.08, 0.133, 0.2, 0.27, 0.33, 0.4, 0.4]
            .into_iter()
            .enumerate()
        {
            let pose = Pose::new(0.0, 0.0, yaw, pico_ipc_types::LocaliserStatus::Tracking);
            assert!(
                !d.observe(Some(&pose), dt),
                "tick {tick}: taken for a refusal"
            );
            d.sent((0.0, 0.0, w));
            yaw += sent * dt;
            sent = w;
        }
        // A turn asked for and not made at all is refused.
        let pose = Pose::new(0.0, 0.0, yaw, pico_ipc_types::LocaliserStatus::Tracking);
        d.observe(Some(&pose), dt);
        d.sent((0.0, 0.0, 0.4));
        assert!(d.observe(Some(&pose), dt));
    }
}
