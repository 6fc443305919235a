//! The supervisor's watch on the base's odometry: chaos on schedule, the
//! no-stall rule in sim time, stale workers, and odometry that stops.

use super::{STALE_AFTER, Supervisor};
use crate::chaos::inject;
use crate::policy::{self, Stall};
use crate::supervise::SuperviseError;
use crate::workers::{Worker, send};
use pico_ipc_types::{AlertKind, Header, SupervisorAlert, Text};
use pico_world::report::ChaosAction;
use std::time::Instant;

impl Supervisor<'_> {
    /// The base's odometry: chaos on schedule, and the no-stall rule in sim time.
    pub(super) fn odometry(&mut self, now: Instant) -> Result<(), SuperviseError> {
        let command = self.command();
        while let Some(odo) = self.ports.odometry.receive()? {
            self.base_tick = odo.header.tick;
            self.last_header = odo.header;
            if self.silence.arrived(now) == Some(Stall::Cleared) && self.launch.watch_standstill {
                tracing::info!(tick = self.base_tick, "odometry arrives again");
                self.note("odometry arrives again", false);
            }
            let t_s = self.sim_offset_s + odo.header.stamp_s();
            for kind in self.chaos.as_mut().map(|c| c.due(t_s)).unwrap_or_default() {
                let done = inject(
                    kind,
                    &mut self.workers,
                    self.chaos.as_mut(),
                    &self.view,
                    &mut self.swapping,
                    now,
                    &command,
                );
                tracing::warn!(tick = self.base_tick, "chaos: {}", done.text);
                if self.launch.print_mission {
                    crate::say!("[supervisor] chaos: {}", done.text);
                }
                if let Some((to, why)) = done.swap_refused {
                    self.swap_refused(&to, why);
                }
                self.logs.chaos.push(ChaosAction {
                    tick: self.base_tick,
                    kind: kind.word().to_owned(),
                    worker: done.worker.unwrap_or_default(),
                    text: done.text,
                });
            }
            if !self.launch.watch_standstill {
                continue;
            }
            let Some(stall) =
                self.watch
                    .observe(odo.x_m, odo.y_m, odo.yaw_rad, odo.header.stamp_s())
            else {
                continue;
            };
            let (kind, text) = match stall {
                Stall::Warn(s) => (
                    AlertKind::Standstill,
                    format!("PICO has stood still for {s:.1} s: recover"),
                ),
                Stall::Escalate(s) => (
                    AlertKind::StandstillEscalated,
                    format!("PICO has stood still for {s:.1} s: escalating"),
                ),
                Stall::Cleared => (AlertKind::Cleared, "PICO moves again".to_owned()),
            };
            tracing::warn!(tick = self.base_tick, "{text}");
            self.note(&text, false);
            if let Stall::Escalate(_) = stall {
                self.restart_stale(now);
            }
            let still_s = self.watch.still_for(odo.header.stamp_s()) as f32;
            self.alert(kind, still_s, &text, odo.header)?;
        }
        Ok(())
    }

    /// On an escalation, first restart whatever stopped producing; the
    /// recovery motion itself is drive's (only drive commands the base).
    pub(super) fn restart_stale(&mut self, now: Instant) {
        let mut restarted = Vec::new();
        for w in self.workers.iter_mut().filter(|w| !w.spec.base) {
            // Wall time, not ticks: heartbeats sample the tick every 100 ms,
            // which in a fast lockstep run is far behind.
            if let (Some(pid), Some((_, hb)), Some((since, _))) = (w.pid(), w.beat, w.progress)
                && policy::stale(now.saturating_duration_since(since), hb.steps, STALE_AFTER)
            {
                let msg = format!(
                    "`{}` published nothing new since tick {}: restarting it",
                    w.spec.name, hb.header.tick
                );
                tracing::warn!("{msg}");
                restarted.push(msg);
                send(libc::SIGKILL, pid);
            }
        }
        for msg in restarted {
            self.note(&msg, false);
        }
    }

    pub(super) fn alert(
        &mut self,
        kind: AlertKind,
        still_s: f32,
        text: &str,
        header: Header,
    ) -> Result<(), SuperviseError> {
        let mut alert = SupervisorAlert {
            kind_raw: kind.raw(),
            standstill_s: still_s,
            text: Text::new(text),
            ..Default::default()
        };
        alert.header = header;
        self.ports.alerts.publish(alert)?;
        Ok(())
    }

    /// A base that lives but sends no odometry leaves the robot unwatched:
    /// warn, then restart the base (and so the set).
    pub(super) fn odometry_silence(&mut self, now: Instant) -> Result<(), SuperviseError> {
        if !(self.announced_up && self.launch.watch_standstill) {
            return Ok(());
        }
        let Some(stall) = self.silence.check(now) else {
            return Ok(());
        };
        let silent = match stall {
            Stall::Warn(s) | Stall::Escalate(s) => s,
            Stall::Cleared => 0.0,
        };
        let text = format!("no odometry from the base for {silent:.1} s");
        tracing::warn!(tick = self.base_tick, "{text}");
        self.note(&text, false);
        let kind = if let Stall::Escalate(_) = stall {
            if let Some(pid) = self
                .workers
                .iter()
                .find(|w| w.spec.base)
                .and_then(Worker::pid)
            {
                let msg = if self.launch.set.robot {
                    format!(
                        "restarting the bridge (pid {pid}); the rest of the robot set keeps running"
                    )
                } else {
                    format!("restarting the base (pid {pid}), which restarts the set")
                };
                tracing::warn!("{msg}");
                self.note(&msg, false);
                send(libc::SIGKILL, pid);
            }
            AlertKind::StandstillEscalated
        } else {
            AlertKind::Standstill
        };
        self.alert(kind, silent as f32, &text, self.last_header)
    }
}
