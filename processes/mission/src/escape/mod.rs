//! The escape-room state chart.
//!
//! Primary strategy: **Scan** (turn in place until a doorway gap has been seen
//! consistently), **ToDoor** (drive to a point in front of the doorway, facing
//! it), **Through** (drive through the doorway and down the corridor, the
//! potential field keeping PICO off the walls). Fallback — the seed's wall
//! follower: **FindWall** (drive ahead to a wall), **AlignWall** (turn so the
//! wall is on the right), **Follow** (keep it at a set distance), **Corner**
//! (turn left when something is ahead), **IntoGap** (turn right into an
//! opening on the right), then follow the corridor's wall to the finish.

use crate::chart::Chart;
use crate::scan::{range_towards, room_beside};
use pico_ipc_types::{ConditionedScan, DriveMode, DriveTarget, Features, Pose};
use pico_world::{Pose2, Vec2, wrap_angle};
use serde::Deserialize;
use std::f64::consts::{FRAC_PI_2, TAU};

/// Which strategy the escape chart starts with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Strategy {
    /// Find the exit from the doorway gaps and drive out; wall-follow if none.
    FindExit,
    /// The seed's wall follower only.
    WallFollower,
}

/// The escape chart's parameters (`[escape]` in `config/mission.toml`).
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields, default)]
pub struct EscapeConfig {
    /// Which strategy to start with.
    pub strategy: Strategy,
    /// Turn rate while scanning the room, rad/s.
    pub scan_turn_radps: f32,
    /// Sightings of one gap before it counts as the exit.
    pub exit_sightings: u32,
    /// The approach point lies this far in front of the doorway, m.
    pub approach_m: f64,
    /// Speed through the doorway and the corridor with room beside PICO,
    /// m/s.
    pub through_speed_mps: f32,
    /// Through: with less room than this beside the footprint, the speed
    /// falls in proportion, m.
    pub through_slow_within_m: f32,
    /// Through: the share of the speed kept with no room beside the
    /// footprint.
    pub through_slow_share: f32,
    /// Wall follower: distance kept to the wall on the right, m.
    pub follow_distance_m: f32,
    /// Wall follower: forward speed, m/s.
    pub follow_speed_mps: f32,
    /// Wall follower: something this close ahead means a corner, m.
    pub front_stop_m: f32,
    /// Wall follower: the right side farther than this is an opening, m.
    pub opening_m: f32,
}

impl pico_harness::config::Bounded for EscapeConfig {
    fn ranges() -> Vec<pico_harness::config::Range> {
        use pico_harness::config::range;
        vec![
            range("scan-turn-radps", 0.0, 1.2),
            range("exit-sightings", 1.0, 1000.0),
            range("approach-m", 0.0, 5.0),
            range("through-speed-mps", 0.01, 0.5),
            range("through-slow-within-m", 0.0, 1.0),
            range("through-slow-share", 0.0, 1.0),
            range("follow-distance-m", 0.05, 5.0),
            range("follow-speed-mps", 0.01, 0.5),
            range("front-stop-m", 0.05, 5.0),
            range("opening-m", 0.1, 10.0),
        ]
    }
}

impl Default for EscapeConfig {
    fn default() -> Self {
        Self {
            strategy: Strategy::FindExit,
            scan_turn_radps: 0.8,
            exit_sightings: 4,
            approach_m: 0.55,
            through_speed_mps: 0.5,
            through_slow_within_m: 0.1,
            through_slow_share: 0.45,
            follow_distance_m: 0.45,
            follow_speed_mps: 0.3,
            front_stop_m: 0.55,
            opening_m: 1.1,
        }
    }
}

/// The states of the escape chart.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    /// Turning in place, looking for the exit.
    Scan,
    /// Driving to the point in front of the exit.
    ToDoor,
    /// Through the doorway and down the corridor.
    Through,
    /// Wall follower: ahead until a wall.
    FindWall,
    /// Wall follower: turning so the wall is on the right.
    AlignWall,
    /// Wall follower: following the wall on the right.
    Follow,
    /// Wall follower: turning left at a corner.
    Corner,
    /// Wall follower: stepping past the door post before turning right.
    PastPost,
    /// Wall follower: turning right into an opening.
    IntoGap,
    /// Backing straight out of a passage PICO got stuck in, before trying
    /// again (`resume`).
    BackOut,
}

/// A doorway candidate in the odometry frame, averaged over its sightings.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    a: (f64, f64),
    b: (f64, f64),
    seen: u32,
}

/// What the chart wants this tick.
#[derive(Debug, Clone)]
pub struct Output {
    /// The target for drive.
    pub target: DriveTarget,
}

/// The escape chart.
#[derive(Debug, Clone)]
pub struct EscapeMission {
    cfg: EscapeConfig,
    /// The chart (state and announcements).
    pub chart: Chart<State>,
    candidates: Vec<Candidate>,
    exit: Option<Candidate>,
    turned_rad: f64,
    last_yaw: Option<f64>,
    goal_yaw: f64,
    mark: (f64, f64),
    open_ticks: u32,
    /// The doorway's middle and outward normal, fixed once PICO stands in front of it.
    passage: Option<((f64, f64), (f64, f64))>,
    /// Times PICO went back from a doorway it could not get through.
    through_retries: u32,
    /// The farthest PICO got along the passage, and when (Through).
    through_progress: Option<Progress>,
    /// The nearest PICO got to the point in front of the doorway, as its
    /// negated distance, and when (ToDoor).
    approach_progress: Option<Progress>,
    /// Where BackOut goes on.
    resume: State,
}

/// How long, and how fast, PICO backs out of a passage it got stuck in.
const BACK_OUT_S: f64 = 2.0;
/// See [`BACK_OUT_S`].
const BACK_OUT_MPS: f32 = 0.1;

/// PICO that has got no farther along the passage for this long is stuck
/// (on a jamb, after an approach off the doorway's axis): it backs off and
/// approaches again, at most [`THROUGH_RETRIES`] times, then follows walls.
const THROUGH_TIMEOUT_S: f64 = 20.0;
/// See [`THROUGH_TIMEOUT_S`].
const THROUGH_RETRIES: u32 = 2;
/// PICO that has got no nearer to the point in front of the doorway (by
/// [`PROGRESS_M`]) for this long is held (a footprint stop on a wall, a
/// doorway seen where none is): it backs out and follows walls. Well under
/// the 30-second rule, since a held PICO may not be able to turn either.
const APPROACH_TIMEOUT_S: f64 = 8.0;
/// Getting this much farther (along the passage, or to the doorway) is progress.
const PROGRESS_M: f64 = 0.1;

/// The best a quantity got, and when it last got better by [`PROGRESS_M`].
#[derive(Debug, Clone, Copy)]
struct Progress {
    best: f64,
    since_s: f64,
}

impl Progress {
    fn start(value: f64, t_s: f64) -> Self {
        Self {
            best: value,
            since_s: t_s,
        }
    }

    /// Takes the value at `t_s`; how long it has not got better.
    fn stalled_s(&mut self, value: f64, t_s: f64) -> f64 {
        if value > self.best + PROGRESS_M {
            *self = Self::start(value, t_s);
        }
        t_s - self.since_s
    }
}

fn to_world(pose: &Pose, x: f32, y: f32) -> (f64, f64) {
    let world =
        Pose2::new(pose.x_m, pose.y_m, pose.yaw_rad).to_world(Vec2::new(x as f64, y as f64));
    (world.x, world.y)
}

fn dist(a: (f64, f64), b: (f64, f64)) -> f64 {
    (a.0 - b.0).hypot(a.1 - b.1)
}

impl EscapeMission {
    /// The chart at its start.
    pub fn new(cfg: EscapeConfig) -> Self {
        let start = match cfg.strategy {
            Strategy::FindExit => State::Scan,
            Strategy::WallFollower => State::FindWall,
        };
        Self {
            cfg,
            chart: Chart::new(start),
            candidates: Vec::new(),
            exit: None,
            turned_rad: 0.0,
            last_yaw: None,
            goal_yaw: 0.0,
            mark: (0.0, 0.0),
            open_ticks: 0,
            passage: None,
            through_retries: 0,
            through_progress: None,
            approach_progress: None,
            resume: State::FindWall,
        }
    }

    fn observe_gaps(&mut self, pose: &Pose, features: &Features) {
        for g in features.gaps() {
            let a = to_world(pose, g.x0_m, g.y0_m);
            let b = to_world(pose, g.x1_m, g.y1_m);
            let hit = self.candidates.iter_mut().find(|c| {
                (dist(c.a, a) < 0.25 && dist(c.b, b) < 0.25)
                    || (dist(c.a, b) < 0.25 && dist(c.b, a) < 0.25)
            });
            match hit {
                Some(c) => {
                    let (a, b) = if dist(c.a, a) < 0.25 { (a, b) } else { (b, a) };
                    // Recent sightings weigh more: they come from closer and
                    // carry less odometry drift.
                    let k = (1.0 / (c.seen as f64 + 1.0)).max(0.05);
                    c.a = (c.a.0 + (a.0 - c.a.0) * k, c.a.1 + (a.1 - c.a.1) * k);
                    c.b = (c.b.0 + (b.0 - c.b.0) * k, c.b.1 + (b.1 - c.b.1) * k);
                    c.seen += 1;
                }
                None => self.candidates.push(Candidate { a, b, seen: 1 }),
            }
        }
    }

    /// The doorway's middle, and the unit normal pointing from PICO's side out.
    fn door(&self, pose: &Pose) -> Option<((f64, f64), (f64, f64))> {
        let c = self.exit?;
        let m = ((c.a.0 + c.b.0) / 2.0, (c.a.1 + c.b.1) / 2.0);
        let (dx, dy) = (c.b.0 - c.a.0, c.b.1 - c.a.1);
        let len = dx.hypot(dy).max(1e-9);
        let mut n = (-dy / len, dx / len);
        if n.0 * (m.0 - pose.x_m) + n.1 * (m.1 - pose.y_m) < 0.0 {
            n = (-n.0, -n.1);
        }
        Some((m, n))
    }

    /// One tick: what PICO does given the pose (odometry frame), the features
    /// and the conditioned scan, at sim time `t_s`.
    pub fn step(
        &mut self,
        pose: &Pose,
        features: &Features,
        scan: &ConditionedScan,
        t_s: f64,
    ) -> Output {
        if let Some(last) = self.last_yaw {
            self.turned_rad += wrap_angle(pose.yaw_rad - last).abs();
        }
        self.last_yaw = Some(pose.yaw_rad);
        self.observe_gaps(pose, features);
        let front = range_towards(scan, 0.0, 0.35);
        let target = match self.chart.state() {
            State::Scan => self.scan_room(pose, t_s),
            State::ToDoor => self.approach_door(pose, t_s),
            State::Through => self.through_doorway(pose, features, scan, t_s),
            State::FindWall => self.find_wall(pose, front, t_s),
            State::AlignWall | State::Corner => self.align_wall(pose, t_s),
            State::Follow => self.follow(pose, scan, front, t_s),
            State::PastPost => self.past_post(pose, t_s),
            State::BackOut => self.back_out(t_s),
            State::IntoGap => self.turn_into_gap(pose, t_s),
        };
        Output { target }
    }

    /// Scan: turning in place until an opening has been seen often enough
    /// to be the exit, or a full turn showed none.
    fn scan_room(&mut self, pose: &Pose, t_s: f64) -> DriveTarget {
        // The best-seen opening is the doorway; of openings seen about as
        // often, the nearest (deeper ones are the corridor seen through the
        // doorway).
        let here = (pose.x_m, pose.y_m);
        let most = self.candidates.iter().map(|c| c.seen).max().unwrap_or(0);
        let near = |c: &Candidate| dist(((c.a.0 + c.b.0) / 2.0, (c.a.1 + c.b.1) / 2.0), here);
        let best = self
            .candidates
            .iter()
            .filter(|c| c.seen >= self.cfg.exit_sightings && 2 * c.seen >= most)
            .min_by(|a, b| near(a).total_cmp(&near(b)))
            .copied();
        if let Some(c) = best {
            self.exit = Some(c);
            let w = dist(c.a, c.b);
            self.chart
                .say(&format!("I see the exit: a {w:.2} m wide doorway"));
            self.chart.go(
                State::ToDoor,
                &format!("a doorway gap was seen {} times", c.seen),
                t_s,
            );
            DriveTarget::with_mode(DriveMode::Idle)
        } else if self.turned_rad > TAU + 0.3 {
            self.chart.say("I found no exit; I will follow the walls");
            self.chart
                .go(State::FindWall, "a full turn showed no doorway", t_s);
            DriveTarget::with_mode(DriveMode::Idle)
        } else {
            DriveTarget::velocity(0.0, 0.0, self.cfg.scan_turn_radps)
        }
    }

    /// ToDoor: to the point in front of the exit, refining the doorway on
    /// the way; backing out to the wall follower when it cannot be reached.
    fn approach_door(&mut self, pose: &Pose, t_s: f64) -> DriveTarget {
        if let Some(e) = self.exit
            && let Some(c) = self.candidates.iter().find(|c| {
                dist(c.a, e.a) + dist(c.b, e.b) < 0.5 || dist(c.a, e.b) + dist(c.b, e.a) < 0.5
            })
        {
            self.exit = Some(*c);
        }
        let Some((m, n)) = self.door(pose) else {
            return DriveTarget::with_mode(DriveMode::Idle);
        };
        let here = (pose.x_m, pose.y_m);
        let approach = self.cfg.approach_m;
        let a = (m.0 - n.0 * approach, m.1 - n.1 * approach);
        let stalled = self
            .approach_progress
            .get_or_insert(Progress::start(-dist(here, a), t_s))
            .stalled_s(-dist(here, a), t_s);
        if dist(here, a) < 0.1 {
            self.chart
                .go(State::Through, "in front of the doorway", t_s);
            self.passage = Some((m, n));
            self.goal_yaw = n.1.atan2(n.0);
            DriveTarget::face(self.goal_yaw)
        } else if stalled > APPROACH_TIMEOUT_S || self.chart.in_state_s(t_s) > 40.0 {
            // Not approached again: the wall follower takes it, once PICO
            // has backed off whatever held it.
            self.exit = None;
            self.resume = State::FindWall;
            self.chart.go(
                State::BackOut,
                "the doorway could not be reached: backing out",
                t_s,
            );
            DriveTarget::with_mode(DriveMode::Idle)
        } else {
            // Turned towards first, then straight at it: a `Follow` that
            // translates while it turns reaches the point in front of a
            // narrow doorway less reliably (issue 31's escape campaigns).
            DriveTarget::go_to(a.0, a.1, 0.5)
        }
    }

    /// Through: along the passage, its middle re-measured from the gaps
    /// seen until PICO is past it; backing out when stuck in it.
    fn through_doorway(
        &mut self,
        pose: &Pose,
        features: &Features,
        scan: &ConditionedScan,
        t_s: f64,
    ) -> DriveTarget {
        let Some((m, n)) = self.passage else {
            return DriveTarget::with_mode(DriveMode::Idle);
        };
        let along = (pose.x_m - m.0) * n.0 + (pose.y_m - m.1) * n.1;
        let stalled = self
            .through_progress
            .get_or_insert(Progress::start(along, t_s))
            .stalled_s(along, t_s);
        if stalled > THROUGH_TIMEOUT_S {
            self.stuck_in_doorway(t_s);
            return DriveTarget::with_mode(DriveMode::Idle);
        }
        let m = if along > 0.0 {
            m
        } else {
            // Re-measured from the gaps seen now (its direction stays fixed).
            let seen = features
                .gaps()
                .iter()
                .map(|g| {
                    let (a, b) = (
                        to_world(pose, g.x0_m, g.y0_m),
                        to_world(pose, g.x1_m, g.y1_m),
                    );
                    ((a.0 + b.0) / 2.0, (a.1 + b.1) / 2.0)
                })
                .find(|c| dist(*c, m) < 0.3);
            let m = seen.map_or(m, |c| (m.0 + (c.0 - m.0) * 0.3, m.1 + (c.1 - m.1) * 0.3));
            self.passage = Some((m, n));
            m
        };
        self.through(pose, scan, m, n)
    }

    /// Stuck in the doorway: a doorway seen from afar is approached again
    /// (at most [`THROUGH_RETRIES`] times); an opening the wall follower
    /// found is followed on. Straight back first: from a jamb, turning or
    /// driving sideways would only press on it.
    fn stuck_in_doorway(&mut self, t_s: f64) {
        self.passage = None;
        self.through_progress = None;
        if self.exit.is_some() && self.through_retries < THROUGH_RETRIES {
            self.through_retries += 1;
            self.resume = State::ToDoor;
            self.chart.go(
                State::BackOut,
                "stuck in the doorway: backing out to approach it again",
                t_s,
            );
        } else {
            self.resume = State::FindWall;
            self.chart.go(
                State::BackOut,
                "the doorway could not be passed: backing out",
                t_s,
            );
        }
    }

    /// BackOut: straight back for [`BACK_OUT_S`], then on with `resume`.
    fn back_out(&mut self, t_s: f64) -> DriveTarget {
        if self.chart.in_state_s(t_s) > BACK_OUT_S {
            let next = self.resume;
            self.approach_progress = None;
            self.chart.go(next, "backed out", t_s);
            DriveTarget::with_mode(DriveMode::Idle)
        } else {
            DriveTarget::velocity(-BACK_OUT_MPS, 0.0, 0.0)
        }
    }

    /// Through the doorway and along the corridor: face along the passage,
    /// hold its axis (from the doorway's middle; in the corridor, from the
    /// walls on both sides) and drive on.
    fn through(
        &self,
        pose: &Pose,
        scan: &ConditionedScan,
        m: (f64, f64),
        n: (f64, f64),
    ) -> DriveTarget {
        let cfg = &self.cfg;
        let heading_err = wrap_angle(n.1.atan2(n.0) - pose.yaw_rad);
        // Cross-track error: how far left of the passage's axis PICO is.
        let rel = (pose.x_m - m.0, pose.y_m - m.1);
        let mut left_of_axis = n.0 * rel.1 - n.1 * rel.0;
        let (dl, dr) = (
            range_towards(scan, FRAC_PI_2 as f32, 0.05),
            range_towards(scan, -FRAC_PI_2 as f32, 0.05),
        );
        if dl + dr < 1.7 {
            // Between the corridor's walls: centre between them.
            left_of_axis = ((dr - dl) / 2.0) as f64;
        }
        let vy = (-1.5 * left_of_axis).clamp(-0.12, 0.12) as f32;
        let wz = (2.0 * heading_err).clamp(-0.8, 0.8) as f32;
        // As route following does: slower with little room beside PICO (a
        // doorway a few centimetres wider than PICO), the top speed along a
        // corridor with room.
        let within = cfg.through_slow_within_m;
        let room = room_beside(scan, within);
        let share = if within > 0.0 {
            cfg.through_slow_share + (1.0 - cfg.through_slow_share) * room / within
        } else {
            1.0
        };
        let vx = if heading_err.abs() < 0.15 {
            cfg.through_speed_mps * share
        } else {
            0.0
        };
        DriveTarget::velocity(vx, vy, wz)
    }
}

mod walls;

#[cfg(test)]
mod tests;
