//! The referee: independent of the robot stack, it judges bumps, standstills,
//! cabinet visits, the escape and the time limit from the ground truth.

use pico_ipc_types::{
    LiveGeneration, LocaliserStatus, MissionEvent, MissionState, Pose, localiser_name,
};
use pico_world::geometry::Segment;
pub use pico_world::report::{Bump, Claim, Heard, Outcome};
use pico_world::{CABINET_REGION_DEPTH_M, Challenge, Map, Pose2, Vec2, wrap_angle};

pub use pico_world::MAX_STANDSTILL_S;
/// Below these the robot counts as standing still.
const STILL_SPEED_MPS: f64 = 0.005;
const STILL_TURN_RADPS: f64 = 0.01;
/// A visit needs PICO to face the cabinet within this angle.
pub const FACING_TOLERANCE_RAD: f64 = 0.3;

/// The pose stream the consumers follow: generation changes and gaps.
#[derive(Debug, Clone, Default)]
struct PoseWatch {
    live: LiveGeneration,
    last_tick: Option<u64>,
    /// (tick, ticks missing before it) for every gap.
    gaps: Vec<(u64, u64)>,
    /// (tick, from variant, to variant) of every generation change.
    changes: Vec<(u64, u32, u32)>,
    current: Option<(u32, u32)>,
}

impl PoseWatch {
    fn observe(&mut self, p: &Pose) -> bool {
        if !self.live.follow(p) {
            return false;
        }
        let tick = p.header.tick;
        if let Some(last) = self.last_tick
            && tick > last + 1
        {
            self.gaps.push((tick, tick - last - 1));
        }
        self.last_tick = Some(self.last_tick.map_or(tick, |l| l.max(tick)));
        match self.current {
            Some((g, id)) if g != p.generation => {
                self.changes.push((tick, id, p.localiser_id));
                self.current = Some((p.generation, p.localiser_id));
            }
            None => self.current = Some((p.generation, p.localiser_id)),
            _ => {}
        }
        true
    }

    fn swaps(&self) -> Vec<pico_world::report::Swap> {
        self.changes
            .iter()
            .map(|&(tick, from, to)| pico_world::report::Swap {
                tick,
                from: localiser_name(from).to_owned(),
                to: localiser_name(to).to_owned(),
                gap_ticks: self
                    .gaps
                    .iter()
                    .filter(|(t, _)| t.abs_diff(tick) <= 60)
                    .map(|&(_, g)| g)
                    .max()
                    .unwrap_or(0),
            })
            .collect()
    }
}

/// What the footprint touched this tick.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Contact {
    /// The motion was blocked: the footprint would have touched something.
    pub blocked: bool,
    /// The footprint is within 2 cm of something.
    pub near: bool,
}

/// Something the referee noticed this tick.
#[derive(Debug, Clone, PartialEq)]
pub enum Call {
    /// A new contact.
    Bump(Bump),
    /// A visit accepted.
    Visited(u32),
    /// The finish line was crossed.
    Escaped,
    /// The standstill rule was broken.
    Standstill(f64),
}

/// The referee's state.
#[derive(Debug, Clone)]
pub struct Referee {
    challenge: Challenge,
    ordered: Vec<u32>,
    finish: Option<Segment>,
    time_limit_s: f64,
    cabinet_regions: Vec<(Segment, Vec2, f64)>,
    /// Contacts.
    pub bumps: Vec<Bump>,
    in_contact: bool,
    standstill_s: f64,
    /// The longest standstill so far.
    pub max_standstill_s: f64,
    /// Announced arrivals.
    pub claims: Vec<Claim>,
    /// Everything the mission said, in order.
    pub heard: Vec<Heard>,
    poses: PoseWatch,
    /// Cabinets visited (accepted), in order.
    pub visited: Vec<u32>,
    /// Whether the finish line was crossed.
    pub escaped: bool,
    loc_sq: f64,
    loc_n: u64,
    loc_max: f64,
    outcome: Option<(Outcome, String)>,
}

impl Referee {
    /// A referee for a challenge on `map`.
    pub fn new(
        challenge: Challenge,
        map: &Map,
        ordered: Vec<u32>,
        finish: Option<Segment>,
        time_limit_s: f64,
    ) -> Self {
        let cabinet_regions = map
            .cabinets
            .iter()
            .map(|c| (c.front(), c.outward(), c.facing_yaw()))
            .collect();
        Self {
            challenge,
            ordered,
            finish,
            time_limit_s,
            cabinet_regions,
            bumps: Vec::new(),
            in_contact: false,
            standstill_s: 0.0,
            max_standstill_s: 0.0,
            claims: Vec::new(),
            heard: Vec::new(),
            poses: PoseWatch::default(),
            visited: Vec::new(),
            escaped: false,
            loc_sq: 0.0,
            loc_n: 0,
            loc_max: 0.0,
            outcome: None,
        }
    }

    /// The cabinets to visit, in order.
    pub fn ordered(&self) -> &[u32] {
        &self.ordered
    }

    /// How the run ended, once it has.
    pub fn outcome(&self) -> Option<&(Outcome, String)> {
        self.outcome.as_ref()
    }

    fn end(&mut self, outcome: Outcome, reason: String) {
        if self.outcome.is_none() {
            self.outcome = Some((outcome, reason));
        }
    }

    /// Ends the run from outside (a stop request).
    pub fn abort(&mut self, reason: &str) {
        self.end(Outcome::Aborted, reason.to_owned());
    }

    /// Judges one tick: PICO moved from `before` to `after` (which equals
    /// `before` when the motion was blocked by contact), with speed and turn
    /// rate as given, at sim time `t_s`. `near` says whether the footprint is
    /// still within 2 cm of whatever it touched: a contact lasts until PICO
    /// has backed away, so pushing against a wall is one bump, not many.
    #[allow(clippy::too_many_arguments)]
    pub fn on_tick(
        &mut self,
        tick: u64,
        t_s: f64,
        dt: f64,
        before: Pose2,
        after: Pose2,
        speed_mps: f64,
        turn_radps: f64,
        contact: Contact,
    ) -> Vec<Call> {
        let mut calls = Vec::new();
        if contact.blocked && !self.in_contact {
            let b = Bump {
                tick,
                t_s,
                x_m: before.p.x,
                y_m: before.p.y,
            };
            self.bumps.push(b);
            calls.push(Call::Bump(b));
        }
        self.in_contact = contact.blocked || (self.in_contact && contact.near);
        if speed_mps < STILL_SPEED_MPS && turn_radps.abs() < STILL_TURN_RADPS {
            self.standstill_s += dt;
        } else {
            self.standstill_s = 0.0;
        }
        self.max_standstill_s = self.max_standstill_s.max(self.standstill_s);
        if self.standstill_s > MAX_STANDSTILL_S {
            calls.push(Call::Standstill(self.standstill_s));
            self.end(
                Outcome::Failed,
                format!("PICO stood still for more than {MAX_STANDSTILL_S} s"),
            );
        }
        if let Some(finish) = self.finish
            && !self.escaped
            && Segment::new(before.p, after.p).intersects(&finish)
        {
            self.escaped = true;
            calls.push(Call::Escaped);
            if self.challenge == Challenge::Escape {
                self.end(Outcome::Success, "PICO crossed the finish line".into());
            }
        }
        if t_s >= self.time_limit_s {
            self.end(
                Outcome::Timeout,
                format!("the time limit of {} s passed", self.time_limit_s),
            );
        }
        calls
    }

    /// Whether `pose` is in cabinet `c`'s front region and facing it; `Err` says why not.
    pub fn at_cabinet(&self, c: u32, pose: Pose2) -> Result<(), String> {
        let Some(&(front, out, facing)) = self.cabinet_regions.get(c as usize) else {
            return Err(format!("there is no cabinet {c}"));
        };
        let along = front.b - front.a;
        let len = along.norm();
        let rel = pose.p - front.a;
        let t = rel.dot(&along) / len;
        let depth = rel.dot(&out);
        if !(0.0..=len).contains(&t) || !(0.0..=CABINET_REGION_DEPTH_M).contains(&depth) {
            return Err(format!(
                "PICO at ({:.2}, {:.2}) is outside the region in front of cabinet {c}",
                pose.p.x, pose.p.y
            ));
        }
        let off = wrap_angle(pose.yaw - facing).abs();
        if off > FACING_TOLERANCE_RAD {
            return Err(format!("PICO faces {off:.2} rad away from cabinet {c}"));
        }
        Ok(())
    }

    /// Hears what the mission says at `tick`, with PICO truly at `pose`.
    pub fn on_announce(&mut self, tick: u64, pose: Pose2, msg: &MissionState) -> Vec<Call> {
        let mut calls = Vec::new();
        // Once the run is over nothing more counts (and what arrives after
        // the deciding announcement depends only on timing).
        if self.outcome.is_some() {
            return calls;
        }
        self.heard.push(Heard {
            tick,
            event: match msg.event() {
                Ok(MissionEvent::Transition) => "transition",
                Ok(MissionEvent::Say) => "say",
                Ok(MissionEvent::ArrivedAtCabinet) => "arrived",
                Ok(MissionEvent::Finished) => "finished",
                Ok(MissionEvent::GaveUp) => "gave-up",
                Err(_) => "unknown",
            }
            .to_owned(),
            from: msg.from.as_str().to_owned(),
            to: msg.to.as_str().to_owned(),
            text: msg.text.as_str().to_owned(),
        });
        match msg.event() {
            Ok(MissionEvent::ArrivedAtCabinet) => {
                let c = msg.cabinet;
                let verdict = self.at_cabinet(c, pose);
                let accepted = verdict.is_ok();
                self.claims.push(Claim {
                    cabinet: c,
                    tick,
                    accepted,
                    reason: verdict.err().unwrap_or_default(),
                });
                if accepted && !self.visited.contains(&c) {
                    self.visited.push(c);
                    calls.push(Call::Visited(c));
                    if self.challenge == Challenge::Hospital {
                        if !self.ordered.starts_with(&self.visited) {
                            self.end(
                                Outcome::Failed,
                                format!(
                                    "cabinets visited out of order: {:?} of {:?}",
                                    self.visited, self.ordered
                                ),
                            );
                        } else if self.visited == self.ordered {
                            self.end(
                                Outcome::Success,
                                format!("PICO visited cabinets {:?} in order", self.ordered),
                            );
                        }
                    }
                }
            }
            Ok(MissionEvent::GaveUp) => {
                self.end(
                    Outcome::Failed,
                    format!("the mission gave up: {}", msg.text),
                );
            }
            Ok(MissionEvent::Finished)
                if self.challenge == Challenge::Hospital && self.visited != self.ordered =>
            {
                self.end(
                    Outcome::Failed,
                    format!(
                        "the mission finished having visited {:?} of {:?}",
                        self.visited, self.ordered
                    ),
                );
            }
            _ => {}
        }
        calls
    }

    /// Hears a pose on `world/pose` at `tick`, with PICO truly at `truth`:
    /// follows the generation the consumers follow (noting swaps and gaps)
    /// and scores the followed poses that are not initialising.
    pub fn on_pose(&mut self, tick: u64, truth: Pose2, p: &Pose) {
        if !self.poses.observe(p) {
            return;
        }
        if p.header.tick == tick && p.status() != Ok(LocaliserStatus::Initialising) {
            self.on_estimate(truth, Vec2::new(p.x_m, p.y_m));
        }
    }

    /// The swaps seen, each with the longest gap in the followed pose stream
    /// within 2 s of it.
    pub fn swaps(&self) -> Vec<pico_world::report::Swap> {
        self.poses.swaps()
    }

    /// Compares a localiser's estimate with the truth of the same tick.
    pub fn on_estimate(&mut self, truth: Pose2, estimate: Vec2) {
        let e = truth.p.metric_distance(&estimate);
        if e > 0.1 {
            tracing::debug!(
                truth = ?truth,
                estimate = ?estimate,
                error_m = e,
                "the localiser is off by more than 0.1 m"
            );
        }
        self.loc_sq += e * e;
        self.loc_n += 1;
        self.loc_max = self.loc_max.max(e);
    }

    /// RMS and maximum localisation error, when there were estimates.
    pub fn localisation(&self) -> Option<(f64, f64)> {
        (self.loc_n > 0).then(|| ((self.loc_sq / self.loc_n as f64).sqrt(), self.loc_max))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn hospital() -> Map {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../maps/hospital-2019.json");
        Map::load(&path).unwrap()
    }

    #[test]
    fn the_standstill_timer_runs_resets_and_fails_the_run_past_30_s() {
        let map = hospital();
        let mut r = Referee::new(Challenge::Hospital, &map, vec![0], None, 900.0);
        let p = Pose2::new(5.0, 2.5, 0.0);
        let dt = 1.0 / 30.0;
        for k in 0..600 {
            r.on_tick(k, k as f64 * dt, dt, p, p, 0.0, 0.0, Contact::default());
        }
        assert!((r.max_standstill_s - 20.0).abs() < 1e-6);
        // Turning in place is not standing still.
        r.on_tick(600, 20.0, dt, p, p, 0.0, 0.5, Contact::default());
        assert!(r.outcome().is_none());
        for k in 601..1502 {
            r.on_tick(k, k as f64 * dt, dt, p, p, 0.0, 0.0, Contact::default());
        }
        assert!(r.max_standstill_s > 30.0);
        assert_eq!(r.outcome().map(|o| o.0), Some(Outcome::Failed));
    }

    #[test]
    fn a_contact_episode_counts_as_one_bump() {
        let map = hospital();
        let mut r = Referee::new(Challenge::Hospital, &map, vec![0], None, 900.0);
        let p = Pose2::new(5.0, 2.5, 0.0);
        let dt = 1.0 / 30.0;
        let blocked = Contact {
            blocked: true,
            near: true,
        };
        let creeping = Contact {
            blocked: false,
            near: true,
        };
        for k in 0..5 {
            r.on_tick(k, 0.0, dt, p, p, 0.0, 0.0, blocked);
            // Creeping along the wall between blocked ticks is the same contact.
            r.on_tick(k, 0.0, dt, p, p, 0.01, 0.0, creeping);
        }
        assert_eq!(r.bumps.len(), 1);
        r.on_tick(5, 0.0, dt, p, p, 0.1, 0.0, Contact::default());
        r.on_tick(6, 0.0, dt, p, p, 0.0, 0.0, blocked);
        assert_eq!(r.bumps.len(), 2);
    }

    #[test]
    fn a_visit_needs_the_front_region_and_facing_the_cabinet() {
        let map = hospital();
        let r = Referee::new(Challenge::Hospital, &map, vec![0], None, 900.0);
        // Cabinet 0's front is y = 3.4 (x 0.2..0.6), facing the robot at +y.
        let facing = std::f64::consts::FRAC_PI_2;
        assert!(r.at_cabinet(0, Pose2::new(0.4, 3.2, facing)).is_ok());
        assert!(r.at_cabinet(0, Pose2::new(0.4, 3.2, facing + 0.4)).is_err());
        assert!(r.at_cabinet(0, Pose2::new(0.4, 2.9, facing)).is_err());
        assert!(r.at_cabinet(0, Pose2::new(0.9, 3.2, facing)).is_err());
    }
}
