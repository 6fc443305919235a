//! The supervisor's decisions, as pure functions of what it observed and the
//! time: restart types, exponential backoff, restart intensity, hang
//! detection and the no-stall watch.

use crate::set::Restart;
use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// How a worker's process ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    /// Status 0.
    Normal,
    /// A non-zero status or a signal.
    Abnormal,
    /// Status 2: the worker refused its configuration or an input file,
    /// which a restart would not change.
    BadInput,
}

/// Whether a worker that ended so is restarted under `policy` (one that
/// refused its input never is).
pub fn restarts(policy: Restart, exit: Exit) -> bool {
    if exit == Exit::BadInput {
        return false;
    }
    match policy {
        Restart::Permanent => true,
        Restart::Transient => exit != Exit::Normal,
        Restart::Temporary => false,
    }
}

/// The delay before restart number `n` (0-based) within the intensity window:
/// `initial · 2ⁿ`, at most `max`.
pub fn backoff(initial: Duration, max: Duration, n: u32) -> Duration {
    initial.saturating_mul(1u32 << n.min(20)).min(max)
}

/// Restart intensity as in Erlang/OTP: more than `max` restarts within
/// `period` means restarting does not help.
#[derive(Debug, Clone)]
pub struct Intensity {
    max: u32,
    period: Duration,
    recent: VecDeque<Instant>,
}

impl Intensity {
    /// At most `max` restarts in `period`.
    pub fn new(max: u32, period: Duration) -> Self {
        Self {
            max,
            period,
            recent: VecDeque::new(),
        }
    }

    /// Records a restart at `now`; `false` when that exceeds the intensity.
    pub fn record(&mut self, now: Instant) -> bool {
        while self
            .recent
            .front()
            .is_some_and(|&t| now.saturating_duration_since(t) > self.period)
        {
            self.recent.pop_front();
        }
        self.recent.push_back(now);
        self.recent.len() as u32 <= self.max
    }

    /// Restarts within the window (for the backoff exponent).
    pub fn in_window(&self) -> u32 {
        self.recent.len() as u32
    }
}

/// Whether a worker whose last heartbeat came at `last` hangs at `now`.
pub fn hangs(last: Instant, now: Instant, deadline: Duration) -> bool {
    now.saturating_duration_since(last) > deadline
}

pub use pico_world::standstill::{REESCALATE_S, Stall, StandstillWatch};

/// Watches that odometry keeps coming at all (wall time): a base that is
/// alive but sends nothing leaves the robot unwatched, which is judged as
/// standing still.
#[derive(Debug, Clone)]
pub struct SilenceWatch {
    warn: Duration,
    escalate: Duration,
    last: Option<Instant>,
    warned: bool,
    escalated: bool,
}

impl SilenceWatch {
    /// Warn after `warn`, escalate after `escalate` without odometry.
    pub fn new(warn: Duration, escalate: Duration) -> Self {
        Self {
            warn,
            escalate,
            last: None,
            warned: false,
            escalated: false,
        }
    }

    /// Odometry arrived at `now`; `Cleared` when it had been missed.
    pub fn arrived(&mut self, now: Instant) -> Option<Stall> {
        self.last = Some(now);
        let was = self.warned;
        self.warned = false;
        self.escalated = false;
        was.then_some(Stall::Cleared)
    }

    /// Starts the watch afresh (the set restarted): silence counts from `now`.
    pub fn restart(&mut self, now: Instant) {
        self.last = Some(now);
        self.warned = false;
        self.escalated = false;
    }

    /// What the silence up to `now` amounts to, once per threshold.
    pub fn check(&mut self, now: Instant) -> Option<Stall> {
        let silent = now.saturating_duration_since(self.last?);
        if silent >= self.escalate && !self.escalated {
            self.escalated = true;
            self.warned = true;
            return Some(Stall::Escalate(silent.as_secs_f64()));
        }
        if silent >= self.warn && !self.warned {
            self.warned = true;
            return Some(Stall::Warn(silent.as_secs_f64()));
        }
        None
    }
}

/// Whether a worker's outputs went stale: it handled no new tick for longer
/// than `limit` (wall time) while the base went on; a worker that never
/// published per-tick data is not judged.
pub fn stale(since_progress: Duration, worker_steps: u64, limit: Duration) -> bool {
    worker_steps > 0 && since_progress > limit
}

#[cfg(test)]
#[allow(clippy::disallowed_methods)] // a base instant for relative times
mod tests {
    use super::*;

    #[test]
    fn restart_types_follow_otp() {
        assert!(restarts(Restart::Permanent, Exit::Normal));
        assert!(restarts(Restart::Transient, Exit::Abnormal));
        assert!(!restarts(Restart::Transient, Exit::Normal));
        assert!(!restarts(Restart::Temporary, Exit::Abnormal));
    }

    #[test]
    fn a_worker_that_refused_its_input_is_never_restarted() {
        for policy in [Restart::Permanent, Restart::Transient, Restart::Temporary] {
            assert!(!restarts(policy, Exit::BadInput), "{policy:?}");
        }
    }

    #[test]
    fn silent_odometry_warns_escalates_once_and_clears() {
        let t0 = Instant::now();
        let s = Duration::from_secs;
        let mut w = SilenceWatch::new(s(15), s(20));
        assert_eq!(
            w.check(t0 + s(100)),
            None,
            "nothing is judged before the first odometry"
        );
        assert_eq!(w.arrived(t0), None);
        assert_eq!(w.check(t0 + s(14)), None);
        assert!(matches!(w.check(t0 + s(15)), Some(Stall::Warn(_))));
        assert_eq!(w.check(t0 + s(16)), None);
        assert!(matches!(w.check(t0 + s(20)), Some(Stall::Escalate(x)) if x >= 20.0));
        assert_eq!(w.check(t0 + s(25)), None);
        assert_eq!(w.arrived(t0 + s(26)), Some(Stall::Cleared));
        w.restart(t0 + s(30));
        assert_eq!(w.check(t0 + s(44)), None);
    }

    #[test]
    fn backoff_doubles_up_to_the_cap() {
        let ms = Duration::from_millis;
        assert_eq!(backoff(ms(20), ms(2000), 0), ms(20));
        assert_eq!(backoff(ms(20), ms(2000), 3), ms(160));
        assert_eq!(backoff(ms(20), ms(2000), 10), ms(2000));
        assert_eq!(backoff(ms(20), ms(2000), 400), ms(2000));
    }

    #[test]
    fn intensity_counts_only_the_window() {
        let t0 = Instant::now();
        let mut i = Intensity::new(3, Duration::from_secs(10));
        for k in 0..3 {
            assert!(i.record(t0 + Duration::from_secs(k)));
        }
        assert!(
            !i.record(t0 + Duration::from_secs(4)),
            "a fourth within 10 s is too many"
        );
        let mut i = Intensity::new(3, Duration::from_secs(10));
        for k in 0..10 {
            assert!(
                i.record(t0 + Duration::from_secs(5 * k)),
                "one every 5 s is fine"
            );
        }
    }

    #[test]
    fn hang_and_staleness() {
        let t0 = Instant::now();
        assert!(!hangs(
            t0,
            t0 + Duration::from_millis(900),
            Duration::from_secs(1)
        ));
        assert!(hangs(
            t0,
            t0 + Duration::from_millis(1100),
            Duration::from_secs(1)
        ));
        let s = Duration::from_secs;
        assert!(stale(s(2), 5, s(1)));
        assert!(!stale(Duration::from_millis(500), 5, s(1)));
        assert!(
            !stale(s(5), 0, s(1)),
            "a worker that never published is not judged"
        );
    }
}
