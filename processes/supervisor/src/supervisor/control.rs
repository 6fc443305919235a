//! What reaches the supervisor from outside the tick ring: the mission's
//! messages, the referee's calls, and control requests.

use super::Supervisor;
use crate::supervise::{StopCause, SuperviseError};
use crate::swap::start_swap;
use crate::workers::{send, status_table, worker_status};
use pico_ipc_types::topics::roles;
use pico_ipc_types::{ControlKind, ControlReply};
use std::time::Instant;

impl Supervisor<'_> {
    /// What the mission said (the cabinets it announced, printed for `pico
    /// run`) and the referee's calls.
    pub(super) fn mission_messages(&mut self) -> Result<(), SuperviseError> {
        while let Some(m) = self.ports.says.receive()? {
            if m.event() == Ok(pico_ipc_types::MissionEvent::ArrivedAtCabinet)
                && !self.arrived.contains(&m.cabinet)
            {
                self.arrived.push(m.cabinet);
            }
            if self.launch.print_mission {
                crate::print::mission(&m);
            }
        }
        if let Some(calls) = self.ports.calls.as_mut() {
            while let Some(c) = calls.receive()? {
                crate::print::referee(&c);
            }
        }
        Ok(())
    }

    /// `pico status`, `stop`, `restart` and `swap`.
    pub(super) fn control_requests(&mut self, now: Instant) {
        while let Ok(Some(request)) = self.ports.server.receive() {
            let req = *request.payload();
            let reply = match req.kind() {
                Some(ControlKind::Status) => {
                    let workers = worker_status(&self.workers, now);
                    let mut table =
                        status_table(&self.launch.set.name, &self.launch.instance, &workers);
                    table.push_str(&format!("localiser: {}\n", self.view.describe()));
                    if let Some(sw) = &self.swapping {
                        table.push_str(&format!(
                            "swapping to {} (generation {})\n",
                            sw.variant, sw.generation
                        ));
                    }
                    ControlReply::new(true, &table)
                }
                Some(ControlKind::StatusJson) => {
                    let workers = worker_status(&self.workers, now);
                    let localiser = self.view.latest().map(|(variant, generation, status)| {
                        serde_json::json!({
                            "variant": variant, "generation": generation, "status": status,
                        })
                    });
                    let swapping = self.swapping.as_ref().map(|sw| {
                        serde_json::json!({ "variant": sw.variant, "generation": sw.generation })
                    });
                    let status = serde_json::json!({
                        "set": self.launch.set.name,
                        "instance": self.launch.instance,
                        "workers": workers,
                        "localiser": localiser,
                        "swapping": swapping,
                    });
                    ControlReply::new(true, &status.to_string())
                }
                Some(ControlKind::Stop) => {
                    self.cause = Some(StopCause::StopRequested);
                    ControlReply::new(true, "stopping the set")
                }
                Some(ControlKind::Restart) => {
                    match self
                        .workers
                        .iter()
                        .find(|w| w.spec.name == req.name.as_str())
                    {
                        Some(w) => {
                            if let Some(pid) = w.pid() {
                                send(libc::SIGTERM, pid);
                            }
                            ControlReply::new(true, &format!("restarting `{}`", w.spec.name))
                        }
                        None => ControlReply::new(
                            false,
                            &format!("no worker named `{}` in this set", req.name),
                        ),
                    }
                }
                Some(ControlKind::Swap) => {
                    if self.swapping.is_some() {
                        ControlReply::new(false, "a swap is already under way")
                    } else if !self.names_the_localiser(req.name.as_str()) {
                        ControlReply::new(
                            false,
                            &format!("only the localiser can be swapped, not `{}`", req.name),
                        )
                    } else {
                        match start_swap(
                            &self.workers,
                            &self.view,
                            req.variant.as_str(),
                            now,
                            &self.command(),
                        ) {
                            Ok(mut sw) => {
                                // The reply waits for the swap's end.
                                sw.reply_to = Some(request);
                                self.swapping = Some(sw);
                                continue;
                            }
                            Err(e) => {
                                let reply = ControlReply::new(false, &e);
                                self.swap_refused(req.variant.as_str(), e);
                                reply
                            }
                        }
                    }
                }
                None => ControlReply::new(false, "unknown request"),
            };
            let _ = request.send_copy(reply);
        }
    }

    /// Whether a swap request's `name` means the set's localiser: the
    /// role's name (`pico swap localiser`) or its worker's.
    fn names_the_localiser(&self, name: &str) -> bool {
        name == "localiser"
            || self
                .workers
                .iter()
                .any(|w| w.spec.name == name && w.spec.role() == Some(roles::LOCALISER))
    }
}
