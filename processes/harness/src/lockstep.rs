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

/// Inputs that arrive beside the tick ring (the supervisor's alerts), taken
/// in at a tick fixed by their stamp rather than by when they happen to
/// arrive: an input stamped with tick k is due at tick k + `delay`. In
/// lockstep the ring needs far longer than the supervisor to get `delay`
/// ticks on, so the tick an input acts at does not depend on timing; one
/// that still comes late acts at once and is counted.
#[derive(Debug, Clone)]
pub struct StampedInbox<T> {
    delay: u64,
    pending: std::collections::VecDeque<(u64, T)>,
    late: u64,
}

impl<T> StampedInbox<T> {
    /// Inputs act `delay` ticks after their stamp.
    pub fn new(delay: u64) -> Self {
        Self {
            delay,
            pending: Default::default(),
            late: 0,
        }
    }

    /// An input stamped `tick`, received after `handled` (the last tick
    /// this stage handled, if any).
    pub fn push(&mut self, tick: u64, handled: Option<u64>, item: T) {
        if handled.is_some_and(|h| tick + self.delay < h) {
            self.late += 1;
        }
        self.pending.push_back((tick, item));
    }

    /// The inputs due at `tick`, in the order they came.
    pub fn due(&mut self, tick: u64) -> Vec<T> {
        let mut out = Vec::new();
        let mut keep = std::collections::VecDeque::with_capacity(self.pending.len());
        for (stamp, item) in self.pending.drain(..) {
            if stamp + self.delay <= tick {
                out.push(item);
            } else {
                keep.push_back((stamp, item));
            }
        }
        self.pending = keep;
        out
    }

    /// How many inputs came after the tick they were due at.
    pub fn late(&self) -> u64 {
        self.late
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ClockMode::*;

    #[test]
    fn a_stamped_input_acts_at_its_stamp_plus_the_delay_whenever_it_came() {
        let mut a = StampedInbox::new(15);
        let mut b = StampedInbox::new(15);
        // The same alert, stamped 100, arriving early in one run and later in
        // another: both act at tick 115.
        a.push(100, Some(99), "recover");
        for t in 100..115 {
            assert!(a.due(t).is_empty(), "{t}");
            if t == 110 {
                b.push(100, Some(110), "recover");
            }
            assert!(b.due(t).is_empty(), "{t}");
        }
        assert_eq!(a.due(115), vec!["recover"]);
        assert_eq!(b.due(115), vec!["recover"]);
        assert!(a.due(200).is_empty());
        assert_eq!((a.late(), b.late()), (0, 0));
        // One that comes after its tick acts at once and is counted.
        a.push(100, Some(130), "late");
        assert_eq!(a.due(131), vec!["late"]);
        assert_eq!(a.late(), 1);
    }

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
