//! The lockstep tick protocol, as a pure decision.
//!
//! In lockstep the simulator publishes tick k and waits for the base command of
//! tick k. Every pipeline stage publishes exactly one sample per tick on each
//! output, so a stage handles tick k when its trigger input has a new tick k and
//! every synchronous input has reached k too. Backward edges (the mission's goal
//! for the planner, the command for the sim) are read as latest values and are
//! not part of the gate. In real time a stage runs on every new trigger sample
//! with whatever the other inputs last said.

use crate::ClockMode;

/// Decides when a stage may handle a new tick.
#[derive(Debug, Clone, Default)]
pub struct TickGate {
    last: Option<u64>,
}

impl TickGate {
    /// A gate that has handled nothing yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// The last tick handled.
    pub fn last(&self) -> Option<u64> {
        self.last
    }

    /// Returns the tick to handle now, if any, and marks it handled.
    ///
    /// `trigger` is the newest tick of the trigger input; `synced` the newest
    /// ticks of the other synchronous inputs (`None` = nothing received yet).
    pub fn ready(
        &mut self,
        clock: ClockMode,
        trigger: Option<u64>,
        synced: &[Option<u64>],
    ) -> Option<u64> {
        let tick = trigger?;
        if self.last.is_some_and(|last| tick <= last) {
            return None;
        }
        let others_ready = match clock {
            ClockMode::Lockstep => synced.iter().all(|s| s.is_some_and(|s| s >= tick)),
            ClockMode::Realtime => synced.iter().all(Option::is_some),
        };
        if !others_ready {
            return None;
        }
        self.last = Some(tick);
        Some(tick)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ClockMode::*;

    #[test]
    fn lockstep_waits_for_every_synced_input_of_the_tick() {
        let mut gate = TickGate::new();
        assert_eq!(gate.ready(Lockstep, None, &[]), None);
        assert_eq!(gate.ready(Lockstep, Some(1), &[Some(0)]), None);
        assert_eq!(gate.ready(Lockstep, Some(1), &[Some(1)]), Some(1));
        // The same tick is never handled twice.
        assert_eq!(gate.ready(Lockstep, Some(1), &[Some(1)]), None);
        assert_eq!(gate.ready(Lockstep, Some(2), &[None]), None);
        assert_eq!(gate.ready(Lockstep, Some(2), &[Some(2)]), Some(2));
        assert_eq!(gate.last(), Some(2));
    }

    #[test]
    fn a_restarted_upstream_that_skipped_ticks_is_followed() {
        let mut gate = TickGate::new();
        assert_eq!(gate.ready(Lockstep, Some(5), &[Some(5)]), Some(5));
        assert_eq!(gate.ready(Lockstep, Some(9), &[Some(9)]), Some(9));
    }

    #[test]
    fn realtime_runs_on_every_new_trigger() {
        let mut gate = TickGate::new();
        assert_eq!(gate.ready(Realtime, Some(3), &[None]), None);
        assert_eq!(gate.ready(Realtime, Some(3), &[Some(1)]), Some(3));
        assert_eq!(gate.ready(Realtime, Some(4), &[Some(1)]), Some(4));
    }
}
