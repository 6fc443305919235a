//! `pico-planner` as a process: the pose of tick k in, the route of tick k out,
//! answering the mission's goal of tick k-1 (the backward edge of the
//! pipeline). Every pose tick is answered, in order, so that in lockstep the
//! mission, which uses the route of the tick before its own, always finds it;
//! the planner then works beside the mission instead of before it.

use crate::route_for;
use pico_harness::stage::{Need, Stage, Wake};
use pico_harness::{HarnessError, Node, NodeArgs, Wiring};
use pico_ipc_types::{Header, LiveGeneration, topics};
use pico_world::PointMap;

/// How many of the mission's goals the planner keeps for the backward edge.
const GOALS_KEPT: usize = 16;

/// Declares the planner's stage on `w` and returns its step: every pose of
/// the localiser generation followed, in order, answered with a route to the
/// mission's goal of the tick before.
pub fn stage<W: Wiring>(
    w: &mut W,
    pm: &PointMap,
) -> Result<impl FnMut() -> Result<(), HarnessError> + use<W>, HarnessError> {
    let mut live = LiveGeneration::new();
    let mut poses = Stage::every(w, &topics::POSE)?.keeping(move |p| live.follow(p));
    // Quiet: the goal of tick k-1 was sent before pose k was computed.
    let goals = poses.previous(w, &topics::GOAL, GOALS_KEPT, Wake::Quiet, Need::Nothing)?;
    let mut routes = w.publisher(&topics::ROUTE)?;
    let mut last_answer = None;
    let pm = pm.clone();
    Ok(move || {
        while let Some((tick, pose)) = poses.next_tick()? {
            let goal = goals.for_tick(tick);
            let mut route = route_for(&pm, goal.as_ref(), &pose);
            let answer = (
                route.goal,
                route.status_raw,
                route.count,
                route.length_m.to_bits(),
            );
            if route.request > 0 && last_answer != Some(answer) {
                let ids: Vec<u32> = route.points().iter().map(|p| p.id).collect();
                tracing::info!(tick, goal = route.goal, status = ?route.status(), ?ids, length_m = route.length_m, "route");
                last_answer = Some(answer);
            }
            route.header = Header::at(tick, pose.header.stamp_ns);
            routes.publish(route)?;
        }
        Ok(())
    })
}

/// Runs the planner until stopped.
pub fn run(args: &NodeArgs, pm: &PointMap) -> Result<(), HarnessError> {
    let mut node = Node::new(args, topics::roles::PLANNER)?;
    let step = stage(&mut node, pm)?;
    node.run_stage(step)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use pico_harness::{ClockMode, MemoryBus};
    use pico_ipc_types::{LocaliserStatus, MissionGoal, Pose};
    use std::path::Path;

    fn map() -> PointMap {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../maps");
        let map = pico_world::Map::load(&dir.join("hospital-2019.json")).unwrap();
        PointMap::load(&dir.join("hospital-2019.points.json"), Some(&map)).unwrap()
    }

    fn pose(tick: u64) -> Pose {
        let mut p = Pose::new(0.45, 2.65, 0.0, LocaliserStatus::Tracking);
        p.header = Header::at(tick, 0);
        p
    }

    fn goal(tick: u64, cabinet_point: u32) -> MissionGoal {
        let mut g = MissionGoal::new(Header::at(tick, 0));
        g.active = 1;
        g.goal = cabinet_point;
        g.request = tick;
        g
    }

    #[test]
    fn each_pose_is_answered_with_the_goal_of_the_tick_before_however_late_the_wake_up() {
        let mut bus = MemoryBus::new(ClockMode::Lockstep);
        let mut step = stage(&mut bus, &map()).unwrap();
        // A goal published just before the pose of the next tick.
        bus.publish(&topics::GOAL, goal(1, 1)).unwrap();
        bus.publish(&topics::POSE, pose(2)).unwrap();
        step().unwrap();
        let routes = bus.take(&topics::ROUTE);
        assert_eq!(routes.len(), 1);
        assert_eq!((routes[0].header.tick, routes[0].request), (2, 1));
        // A late wake-up: the goals of ticks 2 and 3 and the poses of 3 and 4
        // all came in before the planner woke.
        bus.publish(&topics::GOAL, goal(2, 2)).unwrap();
        bus.publish(&topics::POSE, pose(3)).unwrap();
        bus.publish(&topics::GOAL, goal(3, 3)).unwrap();
        bus.publish(&topics::POSE, pose(4)).unwrap();
        step().unwrap();
        let answered: Vec<(u64, u64, u32)> = bus
            .take(&topics::ROUTE)
            .iter()
            .map(|r| (r.header.tick, r.request, r.goal))
            .collect();
        assert_eq!(answered, vec![(3, 2, 2), (4, 3, 3)]);
    }

    #[test]
    fn the_stage_is_wired_as_the_ring_declares() {
        let mut bus = MemoryBus::new(ClockMode::Lockstep);
        let _step = stage(&mut bus, &map()).unwrap();
        bus.matches_spec("planner").unwrap();
    }
}
