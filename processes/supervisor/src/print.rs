//! What `pico run` prints: every state change (from, to, why), what PICO says,
//! and what the referee calls.

use pico_ipc_types::{MissionEvent, MissionState, RefereeEvent, RefereeKind};
use std::io::Write;

fn line(text: &str) {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{text}");
    let _ = out.flush();
}

fn clock(tick: u64) -> String {
    format!("[{:>7.2} s]", tick as f64 / 30.0)
}

/// Prints a mission-state sample.
pub fn mission(m: &MissionState) {
    let t = clock(m.header.tick);
    match m.event() {
        Ok(MissionEvent::Transition) => {
            line(&format!("{t} state {} → {}: {}", m.from, m.to, m.text))
        }
        Ok(MissionEvent::Say) => line(&format!("{t} PICO says: {}", m.text)),
        Ok(MissionEvent::ArrivedAtCabinet) => line(&format!(
            "{t} PICO says: I arrived at cabinet {}",
            m.cabinet
        )),
        Ok(MissionEvent::Finished) => line(&format!(
            "{t} PICO says: {}",
            if m.text.as_str().is_empty() {
                "mission complete"
            } else {
                m.text.as_str()
            }
        )),
        Ok(MissionEvent::GaveUp) => line(&format!("{t} PICO gives up: {}", m.text)),
        Err(_) => {}
    }
}

/// Prints a referee event.
pub fn referee(e: &RefereeEvent) {
    let t = clock(e.header.tick);
    match e.kind() {
        Ok(RefereeKind::RunEnded) => {}
        Ok(_) => line(&format!("{t} referee: {}", e.text)),
        Err(_) => {}
    }
}
