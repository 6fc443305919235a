//! Blocked ways: waiting on what stands in the way of a leg, going round
//! it ([`super::detour`]), telling a closed door, and reporting the way
//! blocked when there is no passage.

use super::{HospitalMission, State, detour};
use pico_ipc_types::{Beam, ConditionedScan, DriveMode, DriveTarget, MAX_BLOCKED, Pose, Track};
use pico_world::{Pose2, Vec2};

/// How many times one leg is gone round before it is reported blocked (each
/// way round is planned on what the laser sees then, so a second one knows
/// what the first found behind the obstruction).
const DETOURS_PER_LEG: usize = 3;

/// The room a way round keeps beside PICO's sides, m.
const DETOUR_MARGIN_M: f64 = 0.035;

/// How long PICO waits for people (a wait on one in its way, a leg without
/// progress while they are near: letting them by, following them) before
/// what holds it up counts as an obstruction again, s: people walk on; one
/// who stands for longer is gone round like a box.
pub(super) const PERSON_WAIT_S: f64 = 15.0;

/// A person this close to PICO's centre is near it, m.
const PERSON_NEAR_M: f32 = 1.5;

/// People near PICO this long ago still count as near (they step out of
/// view, turn back and come again), s.
const PERSON_GONE_S: f64 = 3.0;

/// A route blocked is planned again from the blocked leg's first point only
/// while PICO is this close to it, m.
const REPLAN_FROM_M: f64 = 0.6;

/// A point of a way round counts as passed this close to it, m (closer
/// than a route point: the way round hugs what blocks the leg, and passed
/// early, the straight way on to its next point cuts that corner).
pub(super) const DETOUR_PASS_M: f64 = 0.12;

/// Whether two paths join the same two points, either way round.
pub(super) fn same_path(a: [u32; 2], b: [u32; 2]) -> bool {
    a == b || a == [b[1], b[0]]
}

/// What blocks a leg, as a detour and the closed-door check see it.
pub(super) struct Obstruction {
    /// PICO's pose.
    frame: Pose2,
    /// How far ahead on the straight way, m.
    along: f64,
    /// Every point the laser sees, in the map frame.
    seen: Vec<Vec2>,
}

impl HospitalMission {
    /// Where the current leg goes: the next path point, or on the cabinet's
    /// approach the point in front of it (with the cabinet's point id).
    pub(super) fn leg_goal(&self) -> Option<(usize, Vec2)> {
        let (id, wp) = self.waypoint()?;
        if self.resume == State::Approach {
            Some((id, self.order.stands[self.order.visiting].pre))
        } else {
            Some((id, wp))
        }
    }

    /// Waits on a blocked way: back to the leg once it has been clear for
    /// half a second; reported blocked after `blocked-wait-s`.
    pub(super) fn on_wait(
        &mut self,
        pose: &Pose,
        scan: &ConditionedScan,
        here: Vec2,
        now: f64,
    ) -> DriveTarget {
        let Some((id, goal)) = self.leg_goal() else {
            self.plan("the route ended", now);
            return DriveTarget::with_mode(DriveMode::Idle);
        };
        if self.blocked_ahead(pose, scan, goal).is_none() {
            let since = *self.leg.clear_since_s.get_or_insert(now);
            if now - since > 0.5 {
                self.start_leg(now);
                self.chart.go(self.resume, "the way is clear again", now);
                return DriveTarget::with_mode(DriveMode::Halt);
            }
        } else {
            self.leg.clear_since_s = None;
        }
        let person_first = self.person_in_the_way(pose, scan, goal);
        if person_first && self.chart.in_state_s(now) < PERSON_WAIT_S {
            // A person who has stopped (for PICO, perhaps): neither gone
            // round nor reported. PICO waits; drive makes way for them if
            // they want by; they walk on.
            return DriveTarget::with_mode(DriveMode::Halt);
        }
        if self.chart.in_state_s(now) > self.patience(pose, scan, goal) {
            let from = self.route_from().unwrap_or(id);
            let pair = [from as u32, id as u32];
            let seen = self.obstruction(pose, scan, goal);
            let tries = self.ways.detoured.iter().filter(|p| **p == pair).count();
            if matches!(self.resume, State::Drive | State::Approach)
                && tries < DETOURS_PER_LEG
                && let Some(o) = seen.as_ref()
                && let Some((target, passed)) = self.way_round(o, id, goal)
            {
                self.ways.detoured.push(pair);
                let side = if o.frame.to_local(target[0]).y > 0.0 {
                    "left"
                } else {
                    "right"
                };
                let why = if passed {
                    // The point is taken (a person turning on it, a box on
                    // it): it is only a corner of the route, so the way
                    // round goes on to the point after it.
                    self.at_point = Some(id);
                    self.leg.next += 1;
                    format!(
                        "point {id} is taken; going round it to point {}, on its {side}",
                        self.leg.route[self.leg.next].0
                    )
                } else {
                    format!("going round what blocks the way to point {id}, on its {side}")
                };
                tracing::debug!(way = ?target, "the way round");
                self.leg.detour = target;
                self.leg.detour_from = o.frame.p;
                self.start_leg(now);
                self.chart.go(self.resume, &why, now);
                return self.follow(&self.leg.detour);
            }
            if person_first {
                // A person who has stopped (for PICO, perhaps): not a blocked
                // way. PICO waits on; they walk on, or it gets itself out.
                return DriveTarget::with_mode(DriveMode::Halt);
            }
            if from == id || self.ways.blocked.iter().any(|b| same_path(*b, pair)) {
                // Blocked right where the route starts, or again: replanning
                // would give the same leg.
                self.begin_unstick(
                    pose,
                    scan,
                    &format!("the way to point {id} stays blocked"),
                    now,
                );
                return DriveTarget::with_mode(DriveMode::Halt);
            }
            self.block(pair);
            if let Some(door) = seen.as_ref().and_then(|o| self.closed_door(o, goal))
                && !self.ways.closed.iter().any(|c| same_path(*c, pair))
            {
                // Every way through a closed door is closed, not only the
                // one that found it.
                let through = self.known.doors[door].1.clone();
                for p in std::iter::once(pair).chain(through) {
                    if !self.ways.closed.iter().any(|c| same_path(*c, p)) {
                        self.ways.closed.push(p);
                    }
                    self.block(p);
                }
                self.chart
                    .say(&format!("the door on path {from}-{id} is closed"));
            }
            // The new route starts at the leg's first point if PICO is
            // still near it, else (it has driven a way round) at the point
            // nearest to it.
            self.at_point =
                (here.metric_distance(&self.known.points[from]) < REPLAN_FROM_M).then_some(from);
            self.plan(&format!("path {from}-{id} is blocked"), now);
        }
        DriveTarget::with_mode(DriveMode::Halt)
    }

    /// Follows the way round (`detour`) of the leg to point `id`, if there
    /// is one: `None` once it is driven (or there was none), else the target
    /// for this tick (or Wait when the way round is blocked too, or PICO
    /// makes no progress along it).
    pub(super) fn follow_detour(
        &mut self,
        pose: &Pose,
        scan: &ConditionedScan,
        here: Vec2,
        id: usize,
        now: f64,
    ) -> Option<DriveTarget> {
        let &d = self.leg.detour.first()?;
        let leg = self.chart.state();
        Some(
            if let Some((along, across)) = self.stretch_blocked(pose, scan, d) {
                self.leg.detour.clear();
                self.wait(
                leg,
                &format!(
                    "the way round to point {id} is blocked too ({along:.2} m ahead, {across:.2} m off the line)"
                ),
                now,
            )
            } else if self.stuck(here.metric_distance(&d), now) {
                self.leg.detour.clear();
                self.wait(
                    leg,
                    &format!("no progress on the way round to point {id}"),
                    now,
                )
            } else {
                self.follow(&self.leg.detour)
            },
        )
    }

    /// Enters Wait from the leg state `from`.
    pub(super) fn wait(&mut self, from: State, why: &str, now: f64) -> DriveTarget {
        self.resume = from;
        self.leg.clear_since_s = None;
        self.chart.go(State::Wait, why, now);
        DriveTarget::with_mode(DriveMode::Halt)
    }

    /// What blocks the straight way to `goal`, if anything: PICO's frame,
    /// how far ahead, and every point the laser sees, in the map frame.
    pub(super) fn obstruction(
        &self,
        pose: &Pose,
        scan: &ConditionedScan,
        goal: Vec2,
    ) -> Option<Obstruction> {
        let (along, _) = self.blocked_ahead(pose, scan, goal)?;
        let frame = Pose2::new(pose.x_m, pose.y_m, pose.yaw_rad);
        let placed = frame.frame();
        // People seen walking are not gone round: they move on, and drive
        // keeps clear of them (following, or letting them pass first). A
        // way round planned round one would find a passage they walk in
        // closed.
        let seen = scan
            .beams()
            .iter()
            .filter(|b| !self.people().any(|t| of_person(t, b)))
            .map(|b| placed.to_world(Vec2::new(f64::from(b.x_m), f64::from(b.y_m))))
            .collect();
        Some(Obstruction {
            frame,
            along: f64::from(along),
            seen,
        })
    }

    /// A way round what blocks the leg to point `id` at `goal`: round it to
    /// the point itself, or, when there is no way to the point (something
    /// stands on it) and the route goes on from it to another point driven
    /// to, round it to that next point; `true` when the point is passed by.
    fn way_round(&self, o: &Obstruction, id: usize, goal: Vec2) -> Option<(Vec<Vec2>, bool)> {
        if let Some(way) = self.plan_detour(o, goal) {
            return Some((way, false));
        }
        let &(after, next) = self.leg.route.get(self.leg.next + 1)?;
        // The route's last point is a cabinet's, reached by its approach.
        if self.leg.next + 2 >= self.leg.route.len() || after == id {
            return None;
        }
        self.plan_detour(o, next).map(|way| (way, true))
    }

    /// A way round an obstruction on the way to `goal` ([`detour::plan`]):
    /// clear of every point the laser sees and every wall and cabinet by
    /// half PICO's width and [`DETOUR_MARGIN_M`]. (Drive turns PICO to look
    /// where it goes, so that its width is what a passage must hold; its
    /// diagonal only where it turns, which drive checks against the laser.)
    pub(super) fn plan_detour(&self, o: &Obstruction, goal: Vec2) -> Option<Vec<Vec2>> {
        detour::plan(
            o.frame.p,
            goal,
            &o.seen,
            &self.known.walls,
            pico_world::FOOTPRINT_WIDTH_M / 2.0 + DETOUR_MARGIN_M,
        )
    }

    /// Which of the map's doors an obstruction on the way to `goal` is,
    /// closed: within 0.3 m of a door, and the laser seeing something on
    /// most of that door's width ([`detour::spans`]).
    pub(super) fn closed_door(&self, o: &Obstruction, goal: Vec2) -> Option<usize> {
        let at = o
            .frame
            .to_world(o.frame.to_local(goal).normalize() * o.along);
        self.known
            .doors
            .iter()
            .position(|(d, _)| d.distance(at) < 0.3 && detour::spans(d, &o.seen))
    }

    /// Reports `path` blocked to the planner (once, while there is room).
    fn block(&mut self, path: [u32; 2]) {
        if self.ways.blocked.len() < MAX_BLOCKED
            && !self.ways.blocked.iter().any(|b| same_path(*b, path))
        {
            self.ways.blocked.push(path);
        }
    }

    /// What blocks the current leg's stretch of the route, from the route
    /// point before `wp` (or where the route was taken up) to `wp`, ahead of
    /// PICO ([`Self::blocked_along`]).
    pub(super) fn blocked_ahead(
        &self,
        pose: &Pose,
        scan: &ConditionedScan,
        wp: Vec2,
    ) -> Option<(f32, f32)> {
        let half = f64::from(self.cfg.blocked_half_width_m);
        self.blocked_along(pose, scan, (self.leg_from(), wp), half)
    }

    /// What blocks the way round's current stretch, from where it starts to
    /// `d`, ahead of PICO: within half PICO's width of it (the way round was
    /// planned [`DETOUR_MARGIN_M`] wider, on a grid of 5 cm cells).
    /// People on it do not block it: drive follows them or lets them by.
    fn stretch_blocked(&self, pose: &Pose, scan: &ConditionedScan, d: Vec2) -> Option<(f32, f32)> {
        let half = pico_world::FOOTPRINT_WIDTH_M / 2.0;
        self.in_the_way(pose, scan, (self.leg.detour_from, d), half)
            .filter(|(_, b)| !self.people().any(|t| of_person(t, b)))
            .map(|(at, _)| at)
            .min_by(|a, b| a.0.total_cmp(&b.0))
    }

    /// Whether people are near PICO: one is within [`PERSON_NEAR_M`] now,
    /// or was [`PERSON_GONE_S`] ago.
    pub(super) fn people_near(&mut self, now: f64) -> bool {
        if self.people().any(|t| t.x_m.hypot(t.y_m) < PERSON_NEAR_M) {
            self.person_seen_s = Some(now);
        }
        self.person_seen_s.is_some_and(|t| now - t <= PERSON_GONE_S)
    }

    /// What blocks the planned stretch from `from` to `to`, ahead of PICO
    /// (distance ahead of PICO along it, distance off it), if anything. The
    /// stretch was planned clear of the map's walls, and PICO, blending
    /// through corners, drives a little off it: judged from where PICO
    /// stands, the straight way to `to` would graze a doorway's jamb or what
    /// a way round goes round. What the map explains (a wall, a cabinet) is
    /// never in the way, nor is a person walking on (drive keeps clear of
    /// them, following or letting them pass); a person standing and
    /// everything else are.
    pub(super) fn blocked_along(
        &self,
        pose: &Pose,
        scan: &ConditionedScan,
        (from, to): (Vec2, Vec2),
        half: f64,
    ) -> Option<(f32, f32)> {
        self.in_the_way(pose, scan, (from, to), half)
            .filter(|(_, b)| !self.walking_person(b))
            .map(|(at, _)| at)
            .min_by(|a, b| a.0.total_cmp(&b.0))
    }

    /// Every point the laser sees within `half` of the planned stretch from
    /// `from` to `to`, ahead of PICO and not the map's: (distance ahead of
    /// PICO along the stretch, distance off it) and the beam.
    fn in_the_way<'a>(
        &'a self,
        pose: &Pose,
        scan: &'a ConditionedScan,
        (from, to): (Vec2, Vec2),
        half: f64,
    ) -> impl Iterator<Item = ((f32, f32), &'a Beam)> + 'a {
        let here = Vec2::new(pose.x_m, pose.y_m);
        let (from, way) = if (to - from).norm() < 1e-6 {
            (here, to - here)
        } else {
            (from, to - from)
        };
        let len = way.norm();
        let u = if len < 1e-6 { Vec2::zeros() } else { way / len };
        let at = (here - from).dot(&u);
        let frame = Pose2::new(pose.x_m, pose.y_m, pose.yaw_rad).frame();
        let reach = f64::from(self.cfg.blocked_look_m).min(len - at - 0.05);
        scan.beams().iter().filter_map(move |b| {
            let w = frame.to_world(Vec2::new(f64::from(b.x_m), f64::from(b.y_m)));
            let p = w - from;
            let (ahead, off) = (p.dot(&u) - at, p.perp(&u).abs());
            (ahead > 0.1 && ahead < reach && off < half && !self.on_the_map(w))
                .then_some(((ahead as f32, off as f32), b))
        })
    }

    /// Whether the map explains a point the laser sees (map frame): it lies
    /// on a wall or a cabinet's side.
    fn on_the_map(&self, p: Vec2) -> bool {
        self.known
            .walls
            .iter()
            .any(|w| w.distance(p) < ON_THE_MAP_M)
    }

    /// Where the current leg's stretch starts: the route point before the
    /// one driven to, or where PICO took the route up.
    pub(super) fn leg_from(&self) -> Vec2 {
        self.leg
            .next
            .checked_sub(1)
            .and_then(|k| self.leg.route.get(k))
            .map_or(self.leg.route_from, |&(_, p)| p)
    }

    /// Whether the point `b` (robot frame) is part of a person walking on.
    fn walking_person(&self, b: &Beam) -> bool {
        self.people()
            .filter(|t| f64::from(t.vx_mps).hypot(f64::from(t.vy_mps)) >= WALKING_MPS)
            .any(|t| of_person(t, b))
    }

    /// How long a way blocked is waited on before PICO goes round or
    /// reports it: `blocked-wait-s` (a person may walk on), none for what
    /// will not move: a closed door of the map, or something the tracker
    /// has seen standing for [`STANDING_TICKS`] and never moving.
    fn patience(&self, pose: &Pose, scan: &ConditionedScan, goal: Vec2) -> f64 {
        let first = self
            .in_the_way(
                pose,
                scan,
                (self.leg_from(), goal),
                f64::from(self.cfg.blocked_half_width_m),
            )
            .min_by(|a, b| a.0.0.total_cmp(&b.0.0));
        let Some((_, b)) = first else {
            return self.cfg.blocked_wait_s;
        };
        let standing = self
            .tracks
            .iter()
            .any(|t| t.moving == 0 && t.age >= STANDING_TICKS && of_person(t, b));
        let door = || {
            self.obstruction(pose, scan, goal)
                .is_some_and(|o| self.closed_door(&o, goal).is_some())
        };
        // Once every way has been tried again, something PICO took for
        // standing may have moved: it waits as for a person.
        if self.ways.tried_all == 0 && (standing || door()) {
            0.0
        } else {
            self.cfg.blocked_wait_s
        }
    }

    /// Whether what blocks the way to `goal` first is a person (one seen
    /// walking, standing now): the way is not reported blocked for them.
    pub(super) fn person_in_the_way(
        &self,
        pose: &Pose,
        scan: &ConditionedScan,
        goal: Vec2,
    ) -> bool {
        let half = f64::from(self.cfg.blocked_half_width_m);
        self.in_the_way(pose, scan, (self.leg_from(), goal), half)
            .min_by(|a, b| a.0.0.total_cmp(&b.0.0))
            .is_some_and(|(_, b)| self.people().any(|t| of_person(t, b)))
    }
}

/// A point the laser sees this close to a wall or a cabinet's side is the
/// map's, m (the pose is good to a few centimetres while tracking).
const ON_THE_MAP_M: f64 = 0.06;

/// A track seen this many scans and never moving stands where it is (a box,
/// a person standing from the start): the way it blocks is not waited on.
const STANDING_TICKS: u32 = 30;

/// A person going slower than this stands (and is in the way), m/s.
const WALKING_MPS: f64 = 0.08;

/// Whether the point `b` (robot frame) is part of the person `t`.
fn of_person(t: &Track, b: &Beam) -> bool {
    (b.x_m - t.x_m).hypot(b.y_m - t.y_m) <= t.radius_m + 0.15
}
