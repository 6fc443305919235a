//! When drive starts a recovery motion, which one and for how long: the
//! footprint stop (or the base) holding back every request for
//! `held-recovery-s`, or the supervisor's escalated standstill, asks for
//! one; [`recovery`](crate::recovery) chooses it from what is safe now.

use crate::stops::{blocks, turn_blocked};
use crate::{Drive, StepNotes, recovery};
use pico_ipc_types::Beam;

impl Drive {
    /// Starts, keeps or ends the recovery motion at `t_s`; the request it
    /// makes, if one is under way.
    pub(crate) fn recover(
        &mut self,
        beams: &[Beam],
        t_s: f64,
        notes: &mut StepNotes,
    ) -> Option<(f64, f64, f64)> {
        let lim = recovery::RecoveryLimits {
            turn_radps: self.cfg.recovery_turn_radps,
            slide_mps: self.cfg.recovery_mps,
            clearance_m: self.cfg.recovery_clearance_m,
            view_rad: self.cfg.view_rad,
            min_speed_mps: (self.cfg.min_speed_x_mps, self.cfg.min_speed_y_mps),
        };
        if !self.recovery_pending && self.recovery.is_none() {
            return None;
        }
        let came_from = self.trail.came_from();
        let margin = self.cfg.stop_margin_m;
        let refused = self.refused_motion;
        let turn_ok =
            |w: f64| refused != Some(recovery::Motion::Turn(w)) && !turn_blocked(margin, beams, w);
        let slide_ok = |vx: f64, vy: f64| {
            refused != Some(recovery::Motion::Slide(vx, vy)) && !blocks(margin, beams, vx, vy)
        };
        if let Some((until, m)) = self.recovery {
            if t_s >= until {
                self.recovery = None;
            } else if !recovery::still_ok(m, turn_ok, slide_ok) {
                self.recovery =
                    recovery::choose(&lim, beams, came_from, turn_ok, slide_ok).map(|m| (until, m));
                notes.no_way = self.recovery.is_none();
            }
        }
        if self.recovery_pending {
            match recovery::choose(&lim, beams, came_from, turn_ok, slide_ok) {
                Some(m) => {
                    self.recovery = Some((t_s + self.cfg.recovery_s, m));
                    self.recovery_pending = false;
                    tracing::info!(?m, "recovery motion");
                }
                None => notes.no_way = true,
            }
        }
        let (_, m) = self.recovery?;
        notes.recovering = true;
        Some(match m {
            recovery::Motion::Turn(w) => (0.0, 0.0, w),
            recovery::Motion::Slide(vx, vy) => (vx, vy, 0.0),
        })
    }

    /// Watches for the footprint stop, or the base, holding back every
    /// request (`asked`) while nothing comes out (`sent`): past
    /// `held-recovery-s`, a recovery.
    pub(crate) fn watch_held(
        &mut self,
        asked: (f64, f64, f64),
        sent: (f64, f64, f64),
        (stopped, refused): (bool, bool),
        t_s: f64,
    ) {
        // Held: the translation asked for is cut to nothing (a heading
        // correction may still come out), or a turn asked for alone is, or
        // the base did not move for what was sent.
        let (asked_v, sent_v) = (asked.0.hypot(asked.1), sent.0.hypot(sent.1));
        let translation_held = asked_v > 0.02 && sent_v < 1e-3;
        let turn_held = asked_v <= 0.02 && asked.2.abs() > 0.05 && sent.2.abs() < 1e-3;
        let wanted = asked_v > 0.02 || asked.2.abs() > 0.05;
        let held = (stopped && (translation_held || turn_held)) || (wanted && refused);
        if !held || self.recovery.is_some() {
            self.held_since_s = None;
            return;
        }
        let since = *self.held_since_s.get_or_insert(t_s);
        if t_s - since >= self.cfg.held_recovery_s {
            tracing::info!(
                "held back for {:.1} s ({}): recovery motion",
                t_s - since,
                if refused {
                    "the base does not move"
                } else {
                    "the footprint stop"
                }
            );
            self.held_since_s = None;
            self.recovery_pending = true;
        }
    }
}
