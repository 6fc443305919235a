//! The hospital state chart, the seed's: **Localise** at the start (turning
//! in place if the localiser needs more to see), then for every cabinet in
//! order **Plan** a route on the point map and **Drive** it with the
//! potential field on, as one motion: drive is given the route's next points
//! and blends through them, translating and turning at once, and a point
//! counts as passed once PICO is within `pass-radius-m` of it or on the way
//! beyond it; at the cabinet **Approach** the point on its axis in front of
//! it, arriving facing the cabinet, **FaceCabinet** (what turning is left),
//! **Dock** straight into the front region, **Announce** ("I arrived at
//! cabinet N", with a snapshot) and **BackOff**. A way found blocked (a
//! closed door, an obstacle on a path) is **Wait**ed on briefly (a person
//! walks on); then, when the laser and the map show a passage beside it, PICO
//! drives round it ([`detour`]) and rejoins the leg, and only otherwise is the
//! way reported blocked and the route recomputed; a lost pose stops PICO to **Relocalise**
//! (turning in place) before it plans again. **Done** when every cabinet is
//! visited.

use crate::chart::Chart;
use crate::scan::most_open_bearing;
use pico_ipc_types::{
    ConditionedScan, DriveMode, DriveTarget, LocaliserStatus, MAX_BLOCKED, MissionEvent,
    MissionGoal, MissionState, Pose, Route, Track,
};
use pico_world::{Map, PointMap, Segment, Vec2, wrap_angle};

mod blocked;
mod config;
pub mod detour;
mod dock;
mod legs;
pub use config::HospitalConfig;

/// The states of the hospital chart.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    /// Waiting for the localiser (turning in place if needed).
    Localise,
    /// Asking the planner for a route to the next cabinet.
    Plan,
    /// Driving the route through its next points.
    Drive,
    /// The way ahead is blocked; waiting briefly before reporting it.
    Wait,
    /// To the point in front of the cabinet, on its axis.
    Approach,
    /// Turning to face the cabinet.
    FaceCabinet,
    /// The last decimetres to the cabinet's front, straight in.
    Dock,
    /// Announcing the arrival.
    Announce,
    /// Backing away from the cabinet.
    BackOff,
    /// The pose is lost: stopped, turning in place until it is found.
    Relocalise,
    /// Stuck (a way blocked right where PICO stands, or standing still too
    /// long): turning to the most open direction and moving a little.
    Unstick,
    /// Every cabinet visited.
    Done,
    /// No way to the next cabinet.
    GaveUp,
}

/// What the chart wants this tick.
#[derive(Debug, Clone)]
pub struct Output {
    /// The target for drive.
    pub target: DriveTarget,
    /// The request for the planner.
    pub goal: MissionGoal,
    /// A snapshot to save: the cabinet just announced.
    pub snapshot: Option<u32>,
}

/// A cabinet's approach: where PICO stands and which way it faces.
#[derive(Debug, Clone, Copy)]
struct Stand {
    /// Where PICO stands to announce.
    point: Vec2,
    /// Where it turns to face the cabinet before docking.
    pre: Vec2,
    facing: f64,
}

/// The hospital chart.
#[derive(Debug, Clone)]
pub struct HospitalMission {
    cfg: HospitalConfig,
    /// The chart (state and announcements).
    pub chart: Chart<State>,
    /// What the map tells, fixed from the start.
    known: Known,
    /// The cabinets to visit and how far the visit has got.
    order: Order,
    /// The ways found blocked, and how they are tried again.
    ways: Ways,
    /// The route being driven and the leg under way.
    leg: Leg,
    /// The last point reached.
    at_point: Option<usize>,
    /// Where PICO is (this tick's pose): a route not from a point reached
    /// starts at the nearest point in sight of it ([`Self::point_in_sight`]).
    here: Vec2,
    request: u64,
    goal: MissionGoal,
    /// Where BackOff started.
    back_from: Vec2,
    /// Whether the back-off follows a visit (else a failed approach).
    visited_last: bool,
    /// The leg state a Wait returns to.
    resume: State,
    /// Where and when PICO last moved (position, heading, time).
    still: (Vec2, f64, f64),
    /// The heading Unstick turns to.
    unstick_yaw: f64,
    /// Every track of this tick's scan.
    tracks: Vec<Track>,
    /// When a person was last near PICO: waiting for people is not being
    /// stuck, for up to [`blocked::PERSON_WAIT_S`].
    person_seen_s: Option<f64>,
}

/// What the map tells the chart, fixed from the start.
#[derive(Debug, Clone)]
struct Known {
    /// The point map's points.
    points: Vec<Vec2>,
    /// The map's walls and cabinets, which a detour must clear.
    walls: Vec<Segment>,
    /// The map's doors, each with the point-map paths (backups too) that
    /// go through it.
    doors: Vec<(Segment, Vec<[u32; 2]>)>,
}

/// The cabinets to visit, in order, and the visit under way.
#[derive(Debug, Clone)]
struct Order {
    /// The cabinets, in order.
    cabinets: Vec<u32>,
    /// Each cabinet's point on the point map.
    cabinet_points: Vec<usize>,
    /// Where PICO stands to announce each.
    stands: Vec<Stand>,
    /// Index into `cabinets` of the cabinet being visited.
    visiting: usize,
}

/// The ways found blocked on the way to the cabinet being visited.
#[derive(Debug, Clone, Default)]
struct Ways {
    /// The paths reported blocked, which the planner routes round.
    blocked: Vec<[u32; 2]>,
    /// The paths a door was seen closed across: they stay blocked when the
    /// other blocked ways are tried again.
    closed: Vec<[u32; 2]>,
    /// The legs a detour was tried on and not yet driven to their end:
    /// blocked again, they are reported.
    detoured: Vec<[u32; 2]>,
    /// How often every blocked way has been tried again on the way to the
    /// cabinet being visited.
    tried_all: u32,
    /// Routes the planner could not find in a row.
    unreachable: u32,
}

/// The route being driven and the leg of it under way.
#[derive(Debug, Clone)]
struct Leg {
    /// The route's points (id, position).
    route: Vec<(usize, Vec2)>,
    /// Where PICO stood when it took the route up (the first leg's
    /// stretch starts there).
    route_from: Vec2,
    /// Index into `route` of the point driven to.
    next: usize,
    /// The nearest PICO got to that point, and when (progress).
    best_dist: f64,
    /// See `best_dist`.
    best_at_s: f64,
    /// Since when the way ahead has been clear (a Wait ends after a while).
    clear_since_s: Option<f64>,
    /// The points of a detour under way, next first (Drive goes through
    /// them before the leg's point).
    detour: Vec<Vec2>,
    /// Where the way round's current stretch starts (where it was planned
    /// from, then each of its points as it is passed).
    detour_from: Vec2,
}

/// Why the chart cannot start.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum HospitalError {
    /// A cabinet of the order is not on the map or has no point.
    #[error("cabinet {0} is not on the map or has no point on the point map")]
    UnknownCabinet(u32),
    /// Nothing to visit.
    #[error("no cabinets to visit")]
    NoCabinets,
}

impl HospitalMission {
    /// A chart visiting `cabinets` in order.
    pub fn new(
        cfg: HospitalConfig,
        map: &Map,
        pm: &PointMap,
        cabinets: &[u32],
    ) -> Result<Self, HospitalError> {
        if cabinets.is_empty() {
            return Err(HospitalError::NoCabinets);
        }
        let mut cabinet_points = Vec::new();
        let mut stands = Vec::new();
        for &c in cabinets {
            let (Some(cab), Some(point)) = (map.cabinets.get(c as usize), pm.cabinet_point(c))
            else {
                return Err(HospitalError::UnknownCabinet(c));
            };
            let f = cab.front();
            cabinet_points.push(point);
            let mid = (f.a + f.b) * 0.5;
            stands.push(Stand {
                point: mid + cab.outward() * cfg.stand_off_m,
                pre: mid + cab.outward() * cfg.pre_stand_m,
                facing: cab.facing_yaw(),
            });
        }
        Ok(Self {
            cfg,
            chart: Chart::new(State::Localise),
            known: Known {
                points: pm.points.clone(),
                walls: map
                    .walls
                    .iter()
                    .copied()
                    .chain(map.cabinets.iter().flat_map(|c| c.sides))
                    .collect(),
                doors: map
                    .doors
                    .iter()
                    .map(|d| (*d, paths_through(pm, d)))
                    .collect(),
            },
            order: Order {
                cabinets: cabinets.to_vec(),
                cabinet_points,
                stands,
                visiting: 0,
            },
            ways: Ways::default(),
            leg: Leg {
                route: Vec::new(),
                route_from: Vec2::zeros(),
                next: 0,
                best_dist: f64::INFINITY,
                best_at_s: 0.0,
                clear_since_s: None,
                detour: Vec::new(),
                detour_from: Vec2::zeros(),
            },
            at_point: None,
            here: Vec2::zeros(),
            request: 0,
            goal: MissionGoal::new(Default::default()),
            back_from: Vec2::default(),
            visited_last: false,
            resume: State::Drive,
            still: (Vec2::default(), 0.0, 0.0),
            unstick_yaw: 0.0,
            tracks: Vec::new(),
            person_seen_s: None,
        })
    }

    /// The tracks of this tick's scan: people walking on do not block a
    /// way, and a way is never reported blocked for a person.
    pub fn see_tracks(&mut self, tracks: &[Track]) {
        self.tracks.clear();
        self.tracks.extend_from_slice(tracks);
    }

    /// Goes on after a restart: the cabinets of the order already announced
    /// (`visited`, as the supervisor heard them) are not visited again.
    pub fn skip_visited(&mut self, visited: &[u32]) {
        self.order.visiting = self
            .order
            .cabinets
            .iter()
            .take_while(|c| visited.contains(c))
            .count()
            .min(self.order.cabinets.len() - 1);
    }

    /// The people the tracker follows: its tracks seen moving (robot frame
    /// of this tick's scan).
    fn people(&self) -> impl Iterator<Item = &Track> {
        self.tracks.iter().filter(|t| t.moving != 0)
    }

    /// The paths reported blocked so far.
    pub fn blocked(&self) -> &[[u32; 2]] {
        &self.ways.blocked
    }

    /// Asks the planner for a route to the current cabinet from `from`.
    fn request_route(&mut self, from: Option<usize>) {
        self.request += 1;
        let mut g = MissionGoal::new(Default::default());
        g.request = self.request;
        g.active = 1;
        g.goal = self.order.cabinet_points[self.order.visiting] as u32;
        g.from = from.map_or(u32::MAX, |f| f as u32);
        let n = self.ways.blocked.len().min(MAX_BLOCKED);
        g.blocked[..n].copy_from_slice(&self.ways.blocked[..n]);
        g.blocked_count = n as u32;
        self.goal = g;
    }

    fn plan(&mut self, why: &str, now: f64) {
        self.leg.detour.clear();
        self.request_route(self.route_from());
        self.chart.go(State::Plan, why, now);
    }

    /// The point PICO drives to now.
    fn waypoint(&self) -> Option<(usize, Vec2)> {
        self.leg.route.get(self.leg.next).copied()
    }

    fn start_leg(&mut self, now: f64) {
        self.leg.best_dist = f64::INFINITY;
        self.leg.best_at_s = now;
        self.leg.clear_since_s = None;
    }

    /// One tick: the pose, the scan, the newest route and the sim time.
    pub fn step(
        &mut self,
        pose: &Pose,
        scan: &ConditionedScan,
        route: Option<&Route>,
        now: f64,
    ) -> Output {
        let mut snapshot = None;
        let status = pose.status().unwrap_or(LocaliserStatus::Lost);
        let here = Vec2::new(pose.x_m, pose.y_m);
        self.here = here;
        let state = self.chart.state();
        // (Unstick is a few seconds' manoeuvre on the robot's own frame: it
        // runs to its end, lost or not, and the plan after it relocalises.)
        let moving = !matches!(
            state,
            State::Localise | State::Relocalise | State::Done | State::GaveUp | State::Unstick
        );
        if moving && status != LocaliserStatus::Tracking {
            self.chart.go(
                State::Relocalise,
                &format!("the localiser reports {status:?}"),
                now,
            );
        }
        // The no-stall guard: standing (nearly) still for `unstick-after-s`
        // outside the states that stand on purpose, PICO gets itself out.
        let (mark, mark_yaw, since) = self.still;
        if here.metric_distance(&mark) > self.cfg.still_m
            || wrap_angle(pose.yaw_rad - mark_yaw).abs() > self.cfg.still_rad
        {
            self.still = (here, pose.yaw_rad, now);
        } else if now - since > self.cfg.unstick_after_s
            && !matches!(
                self.chart.state(),
                State::Announce | State::Done | State::GaveUp | State::Unstick
            )
        {
            self.begin_unstick(pose, scan, "standing still too long", now);
        }
        let target = match self.chart.state() {
            State::Localise | State::Relocalise => self.on_localise(status, pose, scan, now),
            State::Plan => self.on_plan(route, pose, now),
            State::Drive => self.on_drive(pose, scan, here, now),
            State::Wait => self.on_wait(pose, scan, here, now),
            State::Approach => self.on_approach(pose, scan, here, now),
            State::FaceCabinet => self.on_face_cabinet(pose, now),
            State::Dock => self.on_dock(pose, scan, now, &mut snapshot),
            State::Announce => self.on_announce(here, now),
            State::BackOff => self.on_back_off(here, now),
            State::Unstick => self.on_unstick(pose, here, now),
            State::Done | State::GaveUp => DriveTarget::with_mode(DriveMode::Idle),
        };
        self.output(target, snapshot)
    }

    /// Localise and Relocalise: standing, then turning in place until the
    /// localiser tracks the pose; still lost after a while, moving to see
    /// more.
    fn on_localise(
        &mut self,
        status: LocaliserStatus,
        pose: &Pose,
        scan: &ConditionedScan,
        now: f64,
    ) -> DriveTarget {
        if status == LocaliserStatus::Tracking {
            self.at_point = None;
            self.plan("the localiser tracks the pose", now);
            DriveTarget::with_mode(DriveMode::Idle)
        } else if self.chart.in_state_s(now) > 2.0 * self.cfg.unstick_after_s {
            // Turning in place has not shown the localiser enough (at the
            // start too: what PICO sees from its start may not tell where
            // it is): move a little towards the most open side, then look
            // again from there.
            self.begin_unstick(
                pose,
                scan,
                "still lost after turning: moving to see more",
                now,
            );
            DriveTarget::with_mode(DriveMode::Halt)
        } else if self.chart.in_state_s(now) > self.cfg.localise_wait_s {
            DriveTarget::velocity(0.0, 0.0, self.cfg.localise_turn_radps)
        } else {
            DriveTarget::with_mode(DriveMode::Halt)
        }
    }

    /// Unstick: turning to the open direction, then ahead slowly, then
    /// planning again.
    fn on_unstick(&mut self, pose: &Pose, here: Vec2, now: f64) -> DriveTarget {
        let in_state_s = self.chart.in_state_s(now);
        if in_state_s > self.cfg.unstick_s {
            self.still = (here, pose.yaw_rad, now);
            self.at_point = None;
            self.plan("moved clear", now);
            DriveTarget::with_mode(DriveMode::Idle)
        } else if wrap_angle(self.unstick_yaw - pose.yaw_rad).abs() > self.cfg.unstick_facing_rad
            && in_state_s < self.cfg.unstick_turn_s
        {
            DriveTarget::face(self.unstick_yaw)
        } else {
            DriveTarget::velocity(self.cfg.unstick_mps, 0.0, 0.0)
        }
    }

    /// Backed off: from a visit, on to the next cabinet from the visited
    /// cabinet's point (or done); from a failed approach, plan again.
    fn after_back_off(&mut self, now: f64) -> DriveTarget {
        if self.visited_last {
            self.visited_last = false;
            self.at_point = Some(self.order.cabinet_points[self.order.visiting - 1]);
            if self.order.visiting >= self.order.cabinets.len() {
                self.chart.go(State::Done, "every cabinet visited", now);
                self.chart.said.push(MissionState::announce(
                    MissionEvent::Finished,
                    0,
                    "every cabinet visited",
                ));
                return DriveTarget::with_mode(DriveMode::Idle);
            }
        } else {
            self.at_point = None;
        }
        self.plan("backed off from the cabinet", now);
        DriveTarget::with_mode(DriveMode::Idle)
    }

    fn output(&self, target: DriveTarget, snapshot: Option<u32>) -> Output {
        let mut goal = self.goal;
        if matches!(self.chart.state(), State::Done | State::GaveUp) {
            goal.active = 0;
        }
        Output {
            target,
            goal,
            snapshot,
        }
    }

    /// Whether the distance to the goal has not improved by 5 cm for
    /// `no-progress-s` (for [`blocked::PERSON_WAIT_S`] while people are
    /// near: PICO may be letting them by); tracks the best distance.
    fn stuck(&mut self, dist: f64, now: f64) -> bool {
        if dist < self.leg.best_dist - 0.05 {
            self.leg.best_dist = dist;
            self.leg.best_at_s = now;
        }
        let limit = if self.people_near(now) {
            self.cfg.no_progress_s.max(blocked::PERSON_WAIT_S)
        } else {
            self.cfg.no_progress_s
        };
        now - self.leg.best_at_s > limit
    }

    /// The supervisor's no-stall watch says PICO has stood still for
    /// `still_s`: unless the chart stands on purpose (announcing, done,
    /// given up), it gets out as when it stands still too long itself — from
    /// Unstick too, towards the most open direction seen now.
    pub fn alerted(&mut self, pose: &Pose, scan: &ConditionedScan, still_s: f32, now: f64) {
        if matches!(
            self.chart.state(),
            State::Announce | State::Done | State::GaveUp
        ) {
            return;
        }
        let why = format!("the supervisor says PICO has stood still for {still_s:.1} s");
        self.begin_unstick(pose, scan, &why, now);
    }

    /// Enters Unstick: faces the most open direction the LRF sees
    /// ([`most_open_bearing`]), then moves a little.
    fn begin_unstick(&mut self, pose: &Pose, scan: &ConditionedScan, why: &str, now: f64) {
        let best = most_open_bearing(scan);
        self.unstick_yaw = wrap_angle(pose.yaw_rad + best);
        self.still = (Vec2::new(pose.x_m, pose.y_m), pose.yaw_rad, now);
        self.chart.go(State::Unstick, why, now);
    }

    /// Where a new route starts: the last point reached, else the nearest
    /// point in sight of PICO.
    fn route_from(&self) -> Option<usize> {
        self.at_point.or_else(|| self.point_in_sight(self.here))
    }

    /// The point-map point nearest to `p` that no wall of the map hides
    /// from it (the straight way to it crosses none), else the nearest at
    /// all. The nearest through a wall (PICO in a hallway beside a room's
    /// point) is one PICO cannot drive to, and a route from it is never
    /// driven.
    fn point_in_sight(&self, p: Vec2) -> Option<usize> {
        let by_distance = |&a: &usize, &b: &usize| {
            let d = |i: usize| self.known.points[i].metric_distance(&p);
            d(a).total_cmp(&d(b))
        };
        let in_sight = |&i: &usize| {
            let way = Segment::new(p, self.known.points[i]);
            !self.known.walls.iter().any(|w| w.intersects(&way))
        };
        let all = 0..self.known.points.len();
        all.clone()
            .filter(in_sight)
            .min_by(by_distance)
            .or_else(|| all.min_by(by_distance))
    }
}

/// The point-map paths (backups too) that cross `door`.
fn paths_through(pm: &PointMap, door: &Segment) -> Vec<[u32; 2]> {
    let mut all = pm.paths();
    all.extend(pm.backup.iter().map(|&(a, b)| (a.min(b), a.max(b))));
    all.sort_unstable();
    all.dedup();
    all.into_iter()
        .filter(|&(a, b)| Segment::new(pm.points[a], pm.points[b]).intersects(door))
        .map(|(a, b)| [a as u32, b as u32])
        .collect()
}

/// Drive to `p`, with the potential field on or (the last centimetres to a
/// cabinet) off.
fn go_to(p: Vec2, speed: f32, avoid: bool) -> DriveTarget {
    DriveTarget {
        avoid: u32::from(avoid),
        ..DriveTarget::go_to(p.x, p.y, speed)
    }
}

#[cfg(test)]
mod tests;
