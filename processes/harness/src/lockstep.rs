//! The lockstep tick protocol, as a pure decision.
//!
//! In lockstep the simulator publishes tick k and waits for the base command of
//! tick k. Every pipeline stage publishes exactly one sample per tick on each
//! output, so a stage handles tick k when its trigger input has a new tick k and
//! every synchronous input has reached k too. Backward edges (the mission's goal
//! for the planner, the command for the sim) are read as latest values and are
//! not part of the gate. In real time a stage runs on every new trigger sample
//! with whatever the other inputs last said.
//!
//! These are the pure decisions; [`crate::stage`] applies them to a stage's
//! declared inputs.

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

/// An input of the tick before: a backward edge of the ring (the mission's
/// goal for the planner, the planner's route for the mission). Tick k uses
/// the newest sample of a tick before k; the last `depth` samples are kept so
/// that it is found even when the sample of tick k (or later) is in too,
/// however the wake-ups fell.
#[derive(Debug, Clone)]
pub struct Previous<T> {
    depth: usize,
    recent: std::collections::VecDeque<T>,
}

impl<T: pico_ipc_types::Validate> Previous<T> {
    /// Keeps the last `depth` samples (at least one).
    pub fn new(depth: usize) -> Self {
        Self {
            depth: depth.max(1),
            recent: Default::default(),
        }
    }

    /// A sample, in arrival order.
    pub fn push(&mut self, sample: T) {
        if self.recent.len() == self.depth {
            self.recent.pop_front();
        }
        self.recent.push_back(sample);
    }

    /// The first tick this input is ready for (the newest sample's tick + 1):
    /// the value to gate on beside the trigger ([`TickGate::ready`]).
    pub fn ready_for(&self) -> Option<u64> {
        self.recent.back().map(|s| s.header().tick + 1)
    }

    /// The sample tick `tick` uses: the newest of a tick before it; in real
    /// time, when there is none, the newest there is.
    pub fn for_tick(&self, clock: ClockMode, tick: u64) -> Option<&T> {
        let before = self.recent.iter().rev().find(|s| s.header().tick < tick);
        match clock {
            ClockMode::Lockstep => before,
            ClockMode::Realtime => before.or(self.recent.back()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ClockMode::*;
    use pico_ipc_types::{Header, MissionGoal};

    fn goal(tick: u64) -> MissionGoal {
        let mut g = <MissionGoal as zerocopy::FromZeros>::new_zeroed();
        g.header = Header::at(tick, 0);
        g
    }

    #[test]
    fn the_tick_before_is_found_whatever_else_came_in() {
        let mut goals = Previous::new(4);
        assert_eq!(goals.ready_for(), None);
        assert!(goals.for_tick(Lockstep, 5).is_none());
        // A goal published just before the pose of the next tick.
        goals.push(goal(4));
        assert_eq!(goals.ready_for(), Some(5));
        assert_eq!(goals.for_tick(Lockstep, 5).unwrap().header.tick, 4);
        // A late wake-up: the goals of ticks 5 and 6 are in by the time tick
        // 5 is handled; tick 5 still uses 4, tick 6 uses 5.
        goals.push(goal(5));
        goals.push(goal(6));
        assert_eq!(goals.for_tick(Lockstep, 5).unwrap().header.tick, 4);
        assert_eq!(goals.for_tick(Lockstep, 6).unwrap().header.tick, 5);
        // Only the last `depth` are kept.
        goals.push(goal(7));
        goals.push(goal(8));
        assert!(goals.for_tick(Lockstep, 5).is_none());
        assert_eq!(goals.for_tick(Lockstep, 6).unwrap().header.tick, 5);
    }

    #[test]
    fn real_time_falls_back_to_the_newest() {
        let mut goals = Previous::new(2);
        goals.push(goal(9));
        assert!(goals.for_tick(Lockstep, 9).is_none());
        assert_eq!(goals.for_tick(Realtime, 9).unwrap().header.tick, 9);
        assert_eq!(goals.for_tick(Realtime, 12).unwrap().header.tick, 9);
    }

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
