//! The supervisor's hot swaps of the localiser: scheduled, under way, done
//! or rolled back, and the replaced localisers retired.

use super::{Logs, Pending, Supervisor};
use crate::supervise::Launch;
use crate::swap::{SwapState, start_swap};
use crate::workers::{Phase, STOP_GRACE, send};
use pico_ipc_types::ControlReply;
use pico_ipc_types::topics::roles;
use pico_world::report::{SwapAttempt, SwapResult};
use std::time::Instant;

impl Supervisor<'_> {
    /// A scheduled swap (`pico run --swap-at`), once the base is there.
    pub(super) fn scheduled_swap(&mut self, now: Instant) {
        let Some((tick, variant)) = self.swap_at.clone() else {
            return;
        };
        if self.base_tick < tick || self.view.tracking.is_none() || self.swapping.is_some() {
            return;
        }
        self.swap_at = None;
        match start_swap(&self.workers, &self.view, &variant, now, &self.command()) {
            Ok(sw) => self.swapping = Some(sw),
            Err(e) => self.swap_refused(&variant, e),
        }
    }

    /// A swap to `to` that could not start, and why: logged and kept for
    /// the report.
    pub(super) fn swap_refused(&mut self, to: &str, why: String) {
        tracing::warn!(tick = self.base_tick, "swap to {to} refused: {why}");
        self.logs.swap_attempts.push(SwapAttempt {
            tick: self.base_tick,
            from: self.view.localiser().to_owned(),
            to: to.to_owned(),
            result: SwapResult::Refused,
            text: why,
        });
    }

    /// A swap under way: done (the consumers follow the new localiser) or
    /// rolled back (it failed), with the reply to whoever asked.
    pub(super) fn swap_progress(&mut self, now: Instant) {
        let Some(sw) = self.swapping.as_mut() else {
            return;
        };
        let state = sw.check(&self.view, now);
        if state == SwapState::Pending {
            return;
        }
        let Some(mut sw) = self.swapping.take() else {
            return;
        };
        let tick = self.base_tick;
        let reply_to = sw.reply_to.take();
        let (result, text) = match state {
            SwapState::Failed(why) => {
                let _ = sw.child.kill();
                let _ = sw.child.wait();
                let text = format!(
                    "swap {} → {} rolled back: {why}; {} kept",
                    sw.from, sw.variant, sw.from
                );
                (SwapResult::RolledBack, text)
            }
            SwapState::Done | SwapState::Pending => {
                let text = format!(
                    "swapped the localiser {} → {} (generation {})",
                    sw.from, sw.variant, sw.generation
                );
                match self
                    .workers
                    .iter_mut()
                    .find(|w| w.spec.role() == Some(roles::LOCALISER))
                {
                    Some(w) => {
                        if let Some(mut old) = w.child.take() {
                            send(libc::SIGTERM, old.id());
                            let _ = old.try_wait();
                            self.retiring.push((old, now));
                        }
                        // The replacement becomes the worker's process.
                        w.child = Some(sw.child);
                        w.spec.args = sw.args;
                        w.phase = Phase::Running;
                        w.started = now;
                        w.beat = None;
                        w.injected = false;
                        w.progress = None;
                    }
                    None => {
                        let _ = sw.child.kill();
                        let _ = sw.child.wait();
                    }
                }
                (SwapResult::Done, text)
            }
        };
        let attempt = SwapAttempt {
            tick,
            from: sw.from,
            to: sw.variant,
            result,
            text,
        };
        finish_swap(self.launch, &mut self.logs, attempt, reply_to);
    }

    /// Replaced localisers: reaped, killed after the grace.
    pub(super) fn retire(&mut self, now: Instant) {
        self.retiring
            .retain_mut(|(child, since)| match child.try_wait() {
                Ok(Some(_)) => false,
                _ if now.saturating_duration_since(*since) > STOP_GRACE => {
                    let _ = child.kill();
                    let _ = child.wait();
                    false
                }
                _ => true,
            });
    }
}

/// Says how a swap ended: the log, the terminal of `pico run`, the reply,
/// and keeps it for the report.
fn finish_swap(launch: &Launch, logs: &mut Logs, attempt: SwapAttempt, reply_to: Option<Pending>) {
    let ok = attempt.result == SwapResult::Done;
    let text = format!("tick {}: {}", attempt.tick, attempt.text);
    if ok {
        tracing::info!("{text}");
    } else {
        tracing::warn!("{text}");
    }
    if launch.print_mission {
        crate::say!("[supervisor] {text}");
    }
    if let Some(req) = reply_to {
        let _ = req.send_copy(ControlReply::new(ok, &text));
    }
    logs.swap_attempts.push(attempt);
}
