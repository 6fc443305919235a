//! Blocked ways: waiting on what stands in the way of a leg, going round
//! it ([`super::detour`]), telling a closed door, and reporting the way
//! blocked when there is no passage.

use super::{HospitalMission, State, detour};
use crate::scan::obstructed_among;
use pico_ipc_types::{Beam, ConditionedScan, DriveMode, DriveTarget, MAX_BLOCKED, Pose, Track};
use pico_world::{Pose2, Vec2};

/// How many times one leg is gone round before it is reported blocked (each
/// way round is planned on what the laser sees then, so a second one knows
/// what the first found behind the obstruction).
const DETOURS_PER_LEG: usize = 3;

/// A point of a way round counts as passed this close to it, m.
const DETOUR_PASS_M: f64 = 0.12;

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
            Some((id, self.stands[self.visiting].pre))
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
            let since = *self.clear_since_s.get_or_insert(now);
            if now - since > 0.5 {
                self.start_leg(now);
                self.chart.go(self.resume, "the way is clear again", now);
                return DriveTarget::with_mode(DriveMode::Halt);
            }
        } else {
            self.clear_since_s = None;
        }
        if self.chart.in_state_s(now) > self.cfg.blocked_wait_s {
            let from = self
                .at_point
                .or_else(|| self.nearest_point(here))
                .unwrap_or(id);
            let pair = [from as u32, id as u32];
            let seen = self.obstruction(pose, scan, goal);
            let tries = self.detoured.iter().filter(|p| **p == pair).count();
            if matches!(self.resume, State::Drive | State::Approach)
                && tries < DETOURS_PER_LEG
                && let Some(o) = seen.as_ref()
                && let Some((target, passed)) = self.way_round(o, id, goal)
            {
                self.detoured.push(pair);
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
                    self.next += 1;
                    format!(
                        "point {id} is taken; going round it to point {}, on its {side}",
                        self.route[self.next].0
                    )
                } else {
                    format!("going round what blocks the way to point {id}, on its {side}")
                };
                tracing::debug!(way = ?target, "the way round");
                self.detour = target;
                self.detour_from = o.frame.p;
                self.start_leg(now);
                self.chart.go(self.resume, &why, now);
                return self.follow(&self.detour);
            }
            if self.person_in_the_way(pose, scan, goal) {
                // A person who has stopped (for PICO, perhaps): not a blocked
                // way. PICO waits on; they walk on, or it gets itself out.
                return DriveTarget::with_mode(DriveMode::Halt);
            }
            if from == id || self.blocked.iter().any(|b| same_path(*b, pair)) {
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
                && !self.closed.iter().any(|c| same_path(*c, pair))
            {
                // Every way through a closed door is closed, not only the
                // one that found it.
                let through = self.doors[door].1.clone();
                for p in std::iter::once(pair).chain(through) {
                    if !self.closed.iter().any(|c| same_path(*c, p)) {
                        self.closed.push(p);
                    }
                    self.block(p);
                }
                self.chart
                    .say(&format!("the door on path {from}-{id} is closed"));
            }
            self.at_point = Some(from);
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
        // A point of the way round is passed by the route points' rule, but
        // close to it: the way round hugs what blocks the leg, and passed
        // early, the straight way on to its next point cuts that corner.
        let leg = self.leg_goal().map(|(_, g)| g);
        while let Some(&d) = self.detour.first()
            && pico_world::passed(here, d, self.detour.get(1).copied().or(leg), DETOUR_PASS_M)
        {
            self.detour_from = self.detour.remove(0);
            self.start_leg(now);
        }
        let &d = self.detour.first()?;
        let leg = self.chart.state();
        Some(
            if let Some((along, across)) = self.stretch_blocked(pose, scan, d) {
                self.detour.clear();
                self.wait(
                leg,
                &format!(
                    "the way round to point {id} is blocked too ({along:.2} m ahead, {across:.2} m off the line)"
                ),
                now,
            )
            } else if self.stuck(here.metric_distance(&d), now) {
                self.detour.clear();
                self.wait(
                    leg,
                    &format!("no progress on the way round to point {id}"),
                    now,
                )
            } else {
                self.follow(&self.detour)
            },
        )
    }

    /// Enters Wait from the leg state `from`.
    pub(super) fn wait(&mut self, from: State, why: &str, now: f64) -> DriveTarget {
        self.resume = from;
        self.clear_since_s = None;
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
        let seen = scan
            .beams()
            .iter()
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
        let &(after, next) = self.route.get(self.next + 1)?;
        // The route's last point is a cabinet's, reached by its approach.
        if self.next + 2 >= self.route.len() || after == id {
            return None;
        }
        self.plan_detour(o, next).map(|way| (way, true))
    }

    /// A way round an obstruction on the way to `goal` ([`detour::plan`]):
    /// clear of every point the laser sees and every wall and cabinet by the
    /// blocked-way half width plus 5 cm.
    pub(super) fn plan_detour(&self, o: &Obstruction, goal: Vec2) -> Option<Vec<Vec2>> {
        detour::plan(
            o.frame.p,
            goal,
            &o.seen,
            &self.walls,
            f64::from(self.cfg.blocked_half_width_m) + 0.05,
        )
    }

    /// Which of the map's doors an obstruction on the way to `goal` is,
    /// closed: within 0.3 m of a door, and the laser seeing something on
    /// most of that door's width ([`detour::spans`]).
    pub(super) fn closed_door(&self, o: &Obstruction, goal: Vec2) -> Option<usize> {
        let at = o
            .frame
            .to_world(o.frame.to_local(goal).normalize() * o.along);
        self.doors
            .iter()
            .position(|(d, _)| d.distance(at) < 0.3 && detour::spans(d, &o.seen))
    }

    /// Reports `path` blocked to the planner (once, while there is room).
    fn block(&mut self, path: [u32; 2]) {
        if self.blocked.len() < MAX_BLOCKED && !self.blocked.iter().any(|b| same_path(*b, path)) {
            self.blocked.push(path);
        }
    }

    /// What blocks the straight way to `wp`, if anything (distance ahead,
    /// distance off the line): people walking on are not in the way (drive
    /// keeps clear of them and follows or lets them pass), people standing
    /// and everything else are.
    pub(super) fn blocked_ahead(
        &self,
        pose: &Pose,
        scan: &ConditionedScan,
        wp: Vec2,
    ) -> Option<(f32, f32)> {
        let local = Pose2::new(pose.x_m, pose.y_m, pose.yaw_rad).to_local(wp);
        obstructed_among(
            scan.beams().iter().filter(|b| !self.walking_person(b)),
            (local.x as f32, local.y as f32),
            0.1,
            self.cfg.blocked_look_m,
            self.cfg.blocked_half_width_m,
        )
    }

    /// What blocks the way round's current stretch, from where it starts to
    /// `d`, ahead of PICO (distance ahead of PICO along it, distance off
    /// it): the stretch was planned clear, and PICO, blending, drifts a
    /// little off it; judged from where PICO stands, the straight way to
    /// `d` would graze what the stretch goes round.
    fn stretch_blocked(&self, pose: &Pose, scan: &ConditionedScan, d: Vec2) -> Option<(f32, f32)> {
        let from = self.detour_from;
        let way = d - from;
        let len = way.norm();
        if len < 1e-6 {
            return self.blocked_ahead(pose, scan, d);
        }
        let u = way / len;
        let at = (Vec2::new(pose.x_m, pose.y_m) - from).dot(&u);
        let frame = Pose2::new(pose.x_m, pose.y_m, pose.yaw_rad).frame();
        let half = f64::from(self.cfg.blocked_half_width_m);
        let reach = f64::from(self.cfg.blocked_look_m).min(len - at - 0.05);
        scan.beams()
            .iter()
            .filter(|b| !self.walking_person(b))
            .map(|b| frame.to_world(Vec2::new(f64::from(b.x_m), f64::from(b.y_m))) - from)
            .map(|p| (p.dot(&u) - at, p.perp(&u).abs()))
            .filter(|&(ahead, off)| ahead > 0.1 && ahead < reach && off < half)
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(ahead, off)| (ahead as f32, off as f32))
    }

    /// Whether the point `b` (robot frame) is part of a person walking on.
    fn walking_person(&self, b: &Beam) -> bool {
        self.people
            .iter()
            .filter(|t| f64::from(t.vx_mps).hypot(f64::from(t.vy_mps)) >= WALKING_MPS)
            .any(|t| of_person(t, b))
    }

    /// Whether what blocks the way to `goal` is a person (one seen walking,
    /// standing now): the way is not reported blocked for them.
    pub(super) fn person_in_the_way(
        &self,
        pose: &Pose,
        scan: &ConditionedScan,
        goal: Vec2,
    ) -> bool {
        let Some((along, across)) = self.blocked_ahead(pose, scan, goal) else {
            return false;
        };
        let local = Pose2::new(pose.x_m, pose.y_m, pose.yaw_rad).to_local(goal);
        let u = local.normalize();
        let (ux, uy) = (u.x as f32, u.y as f32);
        // The point that blocks, back in the robot frame (on either side).
        [1.0f32, -1.0].iter().any(|side| {
            let b = Beam {
                x_m: ux * along - uy * across * side,
                y_m: uy * along + ux * across * side,
                range_m: 0.0,
                index: 0,
            };
            self.people.iter().any(|t| of_person(t, &b))
        })
    }
}

/// A person going slower than this stands (and is in the way), m/s.
const WALKING_MPS: f64 = 0.08;

/// Whether the point `b` (robot frame) is part of the person `t`.
fn of_person(t: &Track, b: &Beam) -> bool {
    (b.x_m - t.x_m).hypot(b.y_m - t.y_m) <= t.radius_m + 0.15
}
