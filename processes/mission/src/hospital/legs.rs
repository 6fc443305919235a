//! Following a leg: what the planner's answer makes of the route, passing
//! and catching up with its points, and the drive target towards the next
//! ones (or why PICO waits instead).

use super::{HospitalMission, State, blocked};
use pico_ipc_types::{
    ConditionedScan, DriveMode, DriveTarget, FOLLOW_POINTS, MissionEvent, MissionState, Pose,
    Route, RouteStatus,
};
use pico_world::Vec2;

impl HospitalMission {
    pub(super) fn on_plan(&mut self, route: Option<&Route>, pose: &Pose, now: f64) -> DriveTarget {
        let here = Vec2::new(pose.x_m, pose.y_m);
        let Some(r) = route.filter(|r| r.request == self.request) else {
            return DriveTarget::with_mode(DriveMode::Halt);
        };
        match r.status() {
            Ok(RouteStatus::Found) => {
                self.ways.unreachable = 0;
                self.leg.route = r
                    .points()
                    .iter()
                    .map(|p| (p.id as usize, Vec2::new(p.x_m.into(), p.y_m.into())))
                    .collect();
                self.leg.route_from = here;
                self.leg.next = 0;
                // Already at the first point (or backed off from the cabinet
                // it serves): on to the second.
                if let Some(&(id, _)) = self.leg.route.first()
                    && (self.passed(here, 0)
                        || (self.at_point == Some(id) && self.order.cabinet_points.contains(&id)))
                    && self.leg.route.len() > 1
                {
                    self.at_point = Some(id);
                    self.leg.next = 1;
                }
                let ids: Vec<String> = self
                    .leg
                    .route
                    .iter()
                    .map(|(id, _)| id.to_string())
                    .collect();
                let why = format!(
                    "route to cabinet {}: {} ({:.1} m)",
                    self.order.cabinets[self.order.visiting],
                    ids.join("-"),
                    r.length_m
                );
                self.next_leg(&why, now);
                DriveTarget::with_mode(DriveMode::Idle)
            }
            _ => {
                self.ways.unreachable += 1;
                if self.ways.unreachable >= 3 || self.ways.blocked.is_empty() {
                    let why = format!(
                        "no way to cabinet {}",
                        self.order.cabinets[self.order.visiting]
                    );
                    self.chart.go(State::GaveUp, &why, now);
                    self.chart
                        .said
                        .push(MissionState::announce(MissionEvent::GaveUp, 0, &why));
                } else {
                    // Everything is blocked: a person may have moved on, an
                    // obstacle be passable from another side. Doors seen
                    // closed stay closed.
                    let closed = &self.ways.closed;
                    self.ways
                        .blocked
                        .retain(|p| closed.iter().any(|c| blocked::same_path(*c, *p)));
                    self.ways.detoured.clear();
                    self.ways.tried_all += 1;
                    self.request_route(self.route_from());
                    self.chart
                        .say("every way is blocked; trying them all again");
                }
                DriveTarget::with_mode(DriveMode::Halt)
            }
        }
    }

    /// Starts the leg to the current waypoint: the cabinet's approach for the
    /// last one, else drive on (turning on the way is drive's).
    pub(super) fn next_leg(&mut self, why: &str, now: f64) {
        self.start_leg(now);
        if self.leg.next + 1 >= self.leg.route.len() {
            self.chart.go(State::Approach, why, now);
        } else {
            self.chart.go(State::Drive, why, now);
        }
    }

    /// Whether PICO at `here` has passed the route's point `at`: within
    /// `pass-radius-m` of it, or beyond it on the way to the point after it
    /// and within that distance of that way.
    pub(super) fn passed(&self, here: Vec2, at: usize) -> bool {
        self.leg.route.get(at).is_some_and(|&(_, p)| {
            pico_world::passed(
                here,
                p,
                self.leg.route.get(at + 1).map(|&(_, q)| q),
                self.cfg.pass_radius_m,
            )
        })
    }

    /// Catches up with what PICO has passed of the way ahead (the way
    /// round first, then the route's points up to the cabinet's), as drive
    /// does: the last point passed and everything before it are behind
    /// PICO, also a point it blended past farther off than the pass radius
    /// (following a person, cutting a corner the laser showed room for).
    /// The last route point passed, if any.
    pub(super) fn catch_up(&mut self, here: Vec2, now: f64) -> Option<usize> {
        let last = self.leg.route.len().saturating_sub(1);
        let route = self.leg.next.min(last)..last;
        let ahead: Vec<(Vec2, f64)> = self
            .leg
            .detour
            .iter()
            .map(|&d| (d, blocked::DETOUR_PASS_M))
            .chain(route.map(|k| (self.leg.route[k].1, self.cfg.pass_radius_m)))
            .collect();
        let end = if self.leg.next >= last {
            Some(self.order.stands[self.order.visiting].pre)
        } else {
            self.leg.route.get(last).map(|&(_, p)| p)
        };
        let passed = (0..ahead.len()).rev().find(|&k| {
            let then = ahead.get(k + 1).map(|&(q, _)| q).or(end);
            pico_world::passed(here, ahead[k].0, then, ahead[k].1)
        })?;
        let ways = self.leg.detour.len().min(passed + 1);
        if ways > 0 {
            self.leg.detour_from = self.leg.detour[ways - 1];
            self.leg.detour.drain(..ways);
        }
        self.start_leg(now);
        let mut passed_id = None;
        for _ in ways..=passed {
            let id = self.leg.route[self.leg.next].0;
            // A leg driven to its end may be gone round again another time.
            if let Some(from) = self.at_point {
                self.ways
                    .detoured
                    .retain(|p| *p != [from as u32, id as u32]);
            }
            self.at_point = Some(id);
            self.leg.next += 1;
            tracing::debug!("passed point {id}");
            passed_id = Some(id);
        }
        passed_id
    }

    /// The drive target along the route from the current waypoint: through
    /// `first` (a way round something), then the route's points up to the
    /// cabinet's, and to the point in front of the cabinet, arriving facing
    /// it. Drive is given at most [`FOLLOW_POINTS`] points and the end.
    pub(super) fn follow(&self, first: &[Vec2]) -> DriveTarget {
        let stand = self.order.stands[self.order.visiting];
        let last = self.leg.route.len().saturating_sub(1);
        let path: Vec<(f64, f64)> = first
            .iter()
            .copied()
            .chain(
                self.leg
                    .route
                    .iter()
                    .take(last)
                    .skip(self.leg.next)
                    .map(|&(_, p)| p),
            )
            .map(|p| (p.x, p.y))
            .collect();
        let target = if path.len() > FOLLOW_POINTS {
            // The end beyond the window is not reached before the window
            // moves on: it is only where drive would stop.
            let end = path[FOLLOW_POINTS];
            DriveTarget::follow(&path[..FOLLOW_POINTS], end, self.cfg.cruise_mps)
        } else {
            DriveTarget::follow(&path, (stand.pre.x, stand.pre.y), self.cfg.cruise_mps)
                .facing_at_end(stand.facing)
        };
        DriveTarget { avoid: 1, ..target }
    }

    pub(super) fn on_drive(
        &mut self,
        pose: &Pose,
        scan: &ConditionedScan,
        here: Vec2,
        now: f64,
    ) -> DriveTarget {
        if let Some(id) = self.catch_up(here, now) {
            self.next_leg(&format!("passed point {id}"), now);
            return self.follow(&[]);
        }
        let Some((id, wp)) = self.waypoint() else {
            self.plan("the route ended", now);
            return DriveTarget::with_mode(DriveMode::Idle);
        };
        if let Some(t) = self.follow_detour(pose, scan, here, id, now) {
            return t;
        }
        let dist = here.metric_distance(&wp);
        if let Some((along, across)) = self.blocked_ahead(pose, scan, wp) {
            let why = format!(
                "the way to point {id} is blocked ({along:.2} m ahead, {across:.2} m off the line)"
            );
            return self.wait(State::Drive, &why, now);
        }
        if self.stuck(dist, now) {
            return self.wait(
                State::Drive,
                &format!("no progress towards point {id}"),
                now,
            );
        }
        self.follow(&[])
    }
}
