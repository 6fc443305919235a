//! The robot's time as the set sees it: nanoseconds since the set's first
//! scan, taken from the scans' stamps where they can be trusted and from
//! their arrival where not. It never goes back and never runs ahead of the
//! arrival clock by more than [`MAX_AHEAD`]: a stamp behind the last one, or
//! too far ahead, is refused (the tick's time is its arrival instead), so
//! one scan from the future cannot make every watch of the set think years
//! went by.

use std::time::{Duration, Instant};

/// How far a stamp may run ahead of the arrival clock.
pub const MAX_AHEAD: Duration = Duration::from_millis(500);
/// After this many stamps refused in a row the stamps are taken to have
/// jumped (a robot clock set anew) and are anchored again at the arrival
/// clock.
pub const REANCHOR_AFTER: u32 = 15;
/// The shortest step between two ticks' times.
const MIN_STEP_NS: u64 = 1_000;
/// Refusals are logged at most this often.
const WARN_EVERY: Duration = Duration::from_secs(10);

/// Why a stamp was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refused {
    /// Not after the last tick's time (or before the first stamp).
    Behind,
    /// Further ahead of the arrival clock than [`MAX_AHEAD`].
    Ahead,
}

/// The clock.
#[derive(Debug, Clone)]
pub struct RobotClock {
    /// The time of the first tick (ns): 0 for a fresh set, the last time
    /// before a restart for a restarted bridge.
    from_ns: u64,
    /// The first tick's arrival, and the stamp it is anchored to.
    zero: Option<(Instant, Option<u64>)>,
    last_ns: Option<u64>,
    refused_in_a_row: u32,
    refused_since_warned: u64,
    warned_at: Option<Instant>,
}

impl RobotClock {
    /// A clock whose first tick is at `from_ns`.
    pub fn new(from_ns: u64) -> Self {
        Self {
            from_ns,
            zero: None,
            last_ns: None,
            refused_in_a_row: 0,
            refused_since_warned: 0,
            warned_at: None,
        }
    }

    /// The time of a scan stamped `stamp` (ns since the epoch, if set) that
    /// arrived `now`, and why its stamp was refused, if it was.
    pub fn time_of(&mut self, stamp: Option<u64>, now: Instant) -> (u64, Option<Refused>) {
        let (at, anchor) = *self.zero.get_or_insert((now, stamp));
        let arrival = self.from_ns + now.saturating_duration_since(at).as_nanos() as u64;
        let Some(last) = self.last_ns else {
            self.last_ns = Some(arrival);
            return (arrival, None);
        };
        let by_stamp = match (stamp, anchor) {
            (Some(s), Some(a)) => s.checked_sub(a).map(|d| self.from_ns.saturating_add(d)),
            // Unstamped scans (or a first scan without one): arrival.
            _ => {
                let t = arrival.max(last + MIN_STEP_NS);
                self.last_ns = Some(t);
                return (t, None);
            }
        };
        let verdict = match by_stamp {
            None => Err(Refused::Behind),
            Some(t) if t <= last => Err(Refused::Behind),
            Some(t) if t > arrival + MAX_AHEAD.as_nanos() as u64 => Err(Refused::Ahead),
            Some(t) => Ok(t),
        };
        let (t, refused) = match verdict {
            Ok(t) => {
                self.refused_in_a_row = 0;
                (t, None)
            }
            Err(why) => {
                self.refused_in_a_row += 1;
                let t = arrival.max(last + MIN_STEP_NS);
                if self.refused_in_a_row >= REANCHOR_AFTER
                    && let Some(s) = stamp
                {
                    // The stamps jumped for good: this stamp is now time t.
                    tracing::warn!(
                        "the robot's stamps jumped ({} refused in a row): taking them again from this scan on",
                        self.refused_in_a_row
                    );
                    self.zero = Some((at, Some(s.saturating_sub(t - self.from_ns))));
                    self.refused_in_a_row = 0;
                }
                self.warn(why, now);
                (t, Some(why))
            }
        };
        self.last_ns = Some(t);
        (t, refused)
    }

    /// One warning per [`WARN_EVERY`], counting the refusals between.
    fn warn(&mut self, why: Refused, now: Instant) {
        self.refused_since_warned += 1;
        if self
            .warned_at
            .is_some_and(|w| now.saturating_duration_since(w) < WARN_EVERY)
        {
            return;
        }
        let what = match why {
            Refused::Behind => "behind the last scan's",
            Refused::Ahead => "too far ahead of its arrival",
        };
        tracing::warn!(
            refused = self.refused_since_warned,
            "a scan's stamp is {what}: its time is taken from its arrival instead"
        );
        self.warned_at = Some(now);
        self.refused_since_warned = 0;
    }
}

#[cfg(test)]
#[allow(clippy::disallowed_methods)] // a real Instant to offset the arrivals from
mod tests {
    use super::*;

    const EPOCH: u64 = 1_700_000_000_000_000_000;

    fn at(t0: Instant, ms: u64) -> Instant {
        t0 + Duration::from_millis(ms)
    }

    #[test]
    fn good_stamps_give_the_time_since_the_first() {
        let t0 = Instant::now();
        let mut c = RobotClock::new(0);
        assert_eq!(c.time_of(Some(EPOCH), t0), (0, None));
        // Stamped 33 ms later, arriving 40 ms later (latency): the stamp's time.
        assert_eq!(
            c.time_of(Some(EPOCH + 33_000_000), at(t0, 40)),
            (33_000_000, None)
        );
    }

    #[test]
    fn a_stamp_from_the_future_or_the_past_is_refused_and_time_goes_on_by_arrival() {
        let t0 = Instant::now();
        let mut c = RobotClock::new(0);
        c.time_of(Some(EPOCH), t0);
        let far = 2_147_483_000 * 1_000_000_000;
        let (t, why) = c.time_of(Some(far), at(t0, 33));
        assert_eq!((t, why), (33_000_000, Some(Refused::Ahead)));
        let (t, why) = c.time_of(Some(1_000), at(t0, 66));
        assert_eq!((t, why), (66_000_000, Some(Refused::Behind)));
        // Good stamps again: taken, and never behind what was given.
        let (t, why) = c.time_of(Some(EPOCH + 100_000_000), at(t0, 101));
        assert_eq!((t, why), (100_000_000, None));
        let (t, _) = c.time_of(Some(EPOCH + 100_000_000), at(t0, 102));
        assert!(t > 100_000_000);
    }

    #[test]
    fn stamps_that_jumped_for_good_are_anchored_again() {
        let t0 = Instant::now();
        let mut c = RobotClock::new(0);
        c.time_of(Some(EPOCH), t0);
        let jumped = EPOCH + 3_600_000_000_000;
        let mut last = 0;
        for k in 1..=REANCHOR_AFTER as u64 + 5 {
            let (t, _) = c.time_of(Some(jumped + k * 33_000_000), at(t0, k * 33));
            assert!(t > last, "time went back at {k}");
            assert!(t <= k * 33_000_000 + MAX_AHEAD.as_nanos() as u64);
            last = t;
        }
        let k = REANCHOR_AFTER as u64 + 6;
        let (_, why) = c.time_of(Some(jumped + k * 33_000_000), at(t0, k * 33));
        assert_eq!(why, None, "the new stamps are taken once anchored");
    }

    #[test]
    fn a_restarted_bridge_goes_on_from_the_time_it_is_given() {
        let t0 = Instant::now();
        let mut c = RobotClock::new(90_000_000_000);
        assert_eq!(c.time_of(Some(EPOCH), t0).0, 90_000_000_000);
        assert_eq!(
            c.time_of(Some(EPOCH + 33_000_000), at(t0, 34)).0,
            90_033_000_000
        );
    }

    #[test]
    fn scans_at_1_khz_get_1_ms_steps() {
        let t0 = Instant::now();
        let mut c = RobotClock::new(0);
        let mut last = None;
        for k in 0..1000u64 {
            let (t, why) = c.time_of(
                Some(EPOCH + k * 1_000_000),
                t0 + Duration::from_micros(k * 1000 + 200),
            );
            assert_eq!(why, None);
            if let Some(l) = last {
                assert_eq!(t - l, 1_000_000);
            }
            last = Some(t);
        }
    }
}
