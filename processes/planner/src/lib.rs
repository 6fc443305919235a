//! The planner: answers the mission's goal with a route every tick, planned
//! by [`pico_world::plan`] (Dijkstra on the point map, the seed's "pathpoint
//! route calculation").
//!
//! The `pico-planner` process ([`io`]) answers the mission's goal with a
//! route every tick ([`route_for`]).

pub mod io;

use pico_ipc_types::{MAX_ROUTE_POINTS, MissionGoal, Pose, Route, RoutePoint, RouteStatus};
pub use pico_world::plan::{Plan, dijkstra, plan};
use pico_world::{PointMap, Vec2};

/// The route answering `goal` (or an idle route without one) for PICO at
/// `pose`: from the goal's `from` point, or the point nearest the pose.
pub fn route_for(pm: &PointMap, goal: Option<&MissionGoal>, pose: &Pose) -> Route {
    let mut route = Route::new(Default::default());
    let Some(g) = goal.filter(|g| g.active == 1) else {
        return route;
    };
    route.goal = g.goal;
    route.request = g.request;
    route.status_raw = RouteStatus::Unreachable.raw();
    let n = pm.points.len();
    let from = if (g.from as usize) < n {
        Some(g.from as usize)
    } else {
        pm.nearest(Vec2::new(pose.x_m, pose.y_m))
    };
    let blocked: Vec<(usize, usize)> = g
        .blocked()
        .iter()
        .map(|&[a, b]| (a as usize, b as usize))
        .collect();
    let found = from.and_then(|from| plan(pm, from, g.goal as usize, &blocked));
    if let Some(p) = found.filter(|p| p.points.len() <= MAX_ROUTE_POINTS) {
        route.status_raw = RouteStatus::Found.raw();
        route.length_m = p.length as f32;
        route.count = p.points.len() as u32;
        for (slot, &id) in route.points.iter_mut().zip(&p.points) {
            let at = pm.points[id];
            *slot = RoutePoint {
                id: id as u32,
                x_m: at.x as f32,
                y_m: at.y as f32,
            };
        }
    }
    route
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn seed_map() -> PointMap {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../maps");
        let map = pico_world::Map::load(&dir.join("hospital-2019.json")).unwrap();
        PointMap::load(&dir.join("hospital-2019.points.json"), Some(&map)).unwrap()
    }

    #[test]
    fn the_route_sample_answers_the_goal_from_the_nearest_point() {
        let pm = seed_map();
        let mut goal = MissionGoal::new(Default::default());
        goal.active = 1;
        goal.goal = 1;
        goal.request = 7;
        let pose = Pose::new(0.45, 2.65, 0.0, pico_ipc_types::LocaliserStatus::Tracking);
        let r = route_for(&pm, Some(&goal), &pose);
        assert_eq!(r.status(), Ok(RouteStatus::Found));
        assert_eq!(r.request, 7);
        let ids: Vec<u32> = r.points().iter().map(|p| p.id).collect();
        assert_eq!(ids, vec![13, 14, 15, 1]);
        // The door on 14-15 reported closed: the way round through the hallway.
        goal.blocked[0] = [15, 14];
        goal.blocked_count = 1;
        let r = route_for(&pm, Some(&goal), &pose);
        let ids: Vec<u32> = r.points().iter().map(|p| p.id).collect();
        assert!(ids.contains(&8) && ids.contains(&18), "{ids:?}");
        // Cut off entirely: unreachable, never a made-up route.
        goal.from = 13;
        goal.blocked[1] = [13, 12];
        goal.blocked[2] = [12, 14];
        goal.blocked[3] = [13, 0];
        goal.blocked_count = 4;
        let r = route_for(&pm, Some(&goal), &pose);
        assert_eq!(r.status(), Ok(RouteStatus::Unreachable));
        assert_eq!(r.count, 0);
        // No active goal: an idle route.
        goal.active = 0;
        assert_eq!(
            route_for(&pm, Some(&goal), &pose).status(),
            Ok(RouteStatus::Idle)
        );
    }
}
