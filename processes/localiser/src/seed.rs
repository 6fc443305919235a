//! A hot swap's replacement seeds itself from the live pose stream.
//!
//! The supervisor starts a replacement with the newest tracked pose as
//! `--initial-pose`. Building the map model can take seconds on a loaded
//! machine, and by the time the replacement reads its first scan PICO may
//! have driven on for metres: carrying that seed over such a stretch by
//! odometry alone brings the odometry's drift along. So the replacement
//! (`--live-seed`) first looks at `world/pose` for a tracking pose of an older
//! generation of about the tick it is at, and starts from that one; only when
//! none comes within [`GENERATION_STALE_TICKS`] ticks (the old localiser
//! died meanwhile) does it keep the seed it was given. A restart after a
//! crash has no live pose to wait for and starts from its seed at once.

use pico_ipc_types::{GENERATION_STALE_TICKS, LocaliserStatus, Pose};

/// What to start from, decided at the first scans a replacement reads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Seed {
    /// No live pose yet: skip this tick and look again at the next.
    Wait,
    /// Start from this live pose of an older generation.
    From(Pose),
    /// No live pose came: keep the seed from the command line.
    Keep,
}

/// The newest live pose of an older generation, and when the search began.
#[derive(Debug, Clone)]
pub struct LiveSeed {
    generation: u32,
    newest: Option<Pose>,
    first_tick: Option<u64>,
}

impl LiveSeed {
    /// Searches for a seed for generation `generation`.
    pub fn new(generation: u32) -> Self {
        Self {
            generation,
            newest: None,
            first_tick: None,
        }
    }

    /// Takes in one pose from `world/pose`.
    pub fn observe(&mut self, p: &Pose) {
        if p.generation < self.generation
            && p.status() == Ok(LocaliserStatus::Tracking)
            && self.newest.is_none_or(|n| p.header.tick >= n.header.tick)
        {
            self.newest = Some(*p);
        }
    }

    /// The decision at the scan of `tick`.
    pub fn decide(&mut self, tick: u64) -> Seed {
        let first = *self.first_tick.get_or_insert(tick);
        match self.newest {
            Some(p) if p.header.tick + GENERATION_STALE_TICKS >= tick => Seed::From(p),
            _ if tick >= first + GENERATION_STALE_TICKS => Seed::Keep,
            _ => Seed::Wait,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(generation: u32, tick: u64, status: LocaliserStatus) -> Pose {
        let mut p = Pose::new(1.0, 2.0, 0.5, status);
        p.generation = generation;
        p.header.tick = tick;
        p
    }

    #[test]
    fn the_newest_tracking_pose_of_an_older_generation_is_the_seed() {
        use LocaliserStatus::*;
        let mut s = LiveSeed::new(2);
        s.observe(&pose(1, 2900, Tracking));
        s.observe(&pose(1, 2899, Tracking));
        s.observe(&pose(2, 2901, Tracking));
        s.observe(&pose(1, 2901, Lost));
        assert_eq!(s.decide(2902), Seed::From(pose(1, 2900, Tracking)));
    }

    #[test]
    fn without_a_live_pose_the_given_seed_is_kept_after_a_few_ticks() {
        let mut s = LiveSeed::new(3);
        // The history of a localiser that died long ago.
        s.observe(&pose(2, 100, LocaliserStatus::Tracking));
        assert_eq!(s.decide(500), Seed::Wait);
        assert_eq!(s.decide(502), Seed::Wait);
        assert_eq!(s.decide(503), Seed::Keep);
    }

    #[test]
    fn a_pose_that_comes_while_waiting_is_taken() {
        let mut s = LiveSeed::new(2);
        assert_eq!(s.decide(40), Seed::Wait);
        s.observe(&pose(1, 40, LocaliserStatus::Tracking));
        assert_eq!(
            s.decide(41),
            Seed::From(pose(1, 40, LocaliserStatus::Tracking))
        );
    }
}
