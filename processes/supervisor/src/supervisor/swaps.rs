//! The supervisor's hot swaps of the localiser: scheduled, under way, done
//! or rolled back, and the replaced localisers retired.

use super::{Logs, Pending, Supervisor};
use crate::supervise::Launch;
use crate::swap::{SwapState, start_swap};
use crate::workers::{Phase, STOP_GRACE, send};
use pico_ipc_types::ControlReply;
use pico_ipc_types::topics::roles;
use std::time::Instant;

/// How a swap ended.
enum SwapOutcome {
    /// The consumers follow the new localiser; the old one retires.
    Done,
    /// The new localiser failed; the old one is kept.
    RolledBack,
}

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
            Err(e) => self.logs.swaps.push(format!(
                "tick {}: swap to {variant} refused: {e}",
                self.base_tick
            )),
        }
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
        let (outcome, text) = match state {
            SwapState::Failed(why) => {
                let _ = sw.child.kill();
                let _ = sw.child.wait();
                let text = format!(
                    "tick {tick}: swap {} → {} rolled back: {why}; {} kept",
                    sw.from, sw.variant, sw.from
                );
                (SwapOutcome::RolledBack, text)
            }
            SwapState::Done | SwapState::Pending => {
                let text = format!(
                    "tick {tick}: swapped the localiser {} → {} (generation {})",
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
                (SwapOutcome::Done, text)
            }
        };
        finish_swap(self.launch, &mut self.logs, outcome, text, reply_to);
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

/// Says how a swap ended: the log, the terminal of `pico run`, the reply.
fn finish_swap(
    launch: &Launch,
    logs: &mut Logs,
    outcome: SwapOutcome,
    text: String,
    reply_to: Option<Pending>,
) {
    let ok = matches!(outcome, SwapOutcome::Done);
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
    logs.swaps.push(text);
}
