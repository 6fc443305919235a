//! A state chart that says what it does: every change of state is published
//! with where it came from, where it goes and why.

use pico_ipc_types::{MissionEvent, MissionState};

/// The current state and the announcements of this tick.
#[derive(Debug, Clone)]
pub struct Chart<S: Copy + PartialEq + std::fmt::Debug> {
    state: S,
    since_s: f64,
    /// Announcements made this tick (drained by the caller).
    pub said: Vec<MissionState>,
}

impl<S: Copy + PartialEq + std::fmt::Debug> Chart<S> {
    /// A chart in `start`.
    pub fn new(start: S) -> Self {
        Self {
            state: start,
            since_s: 0.0,
            said: Vec::new(),
        }
    }

    /// The current state.
    pub fn state(&self) -> S {
        self.state
    }

    /// Seconds spent in the current state at `now_s`.
    pub fn in_state_s(&self, now_s: f64) -> f64 {
        now_s - self.since_s
    }

    /// Changes to `to` because of `why`, announcing it.
    pub fn go(&mut self, to: S, why: &str, now_s: f64) {
        if to != self.state {
            self.said.push(MissionState::transition(
                &format!("{:?}", self.state),
                &format!("{to:?}"),
                why,
            ));
            self.state = to;
            self.since_s = now_s;
        }
    }

    /// Says `text` out loud.
    pub fn say(&mut self, text: &str) {
        self.said
            .push(MissionState::announce(MissionEvent::Say, 0, text));
    }
}
