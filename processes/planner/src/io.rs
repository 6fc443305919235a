//! `pico-planner` as a process: the pose of tick k in, the route of tick k out,
//! answering the newest `mission/goal` (read as a latest value: it is the
//! backward edge of the pipeline).

use crate::route_for;
use pico_harness::lockstep::TickGate;
use pico_harness::{Flow, HarnessError, Node, NodeArgs};
use pico_ipc_types::{Header, topics};
use pico_world::PointMap;

/// Runs the planner until stopped.
pub fn run(args: &NodeArgs, pm: &PointMap) -> Result<(), HarnessError> {
    let mut node = Node::new(args, topics::roles::PLANNER)?;
    let mut poses = node.subscribe(&topics::POSE)?;
    let mut live = pico_ipc_types::LiveGeneration::new();
    let mut goals = node.subscribe(&topics::GOAL)?;
    let mut routes = node.publisher(&topics::ROUTE)?;
    let clock = node.clock();
    let mut gate = TickGate::new();
    let mut last_answer = None;
    node.run(|_wake| {
        poses.refresh_with(|p| live.follow(p))?;
        goals.refresh()?;
        let Some(pose) = poses.latest() else {
            return Ok(Flow::Wait);
        };
        let Some(tick) = gate.ready(clock, Some(pose.header.tick), &[]) else {
            return Ok(Flow::Wait);
        };
        let mut route = route_for(pm, goals.latest(), pose);
        let answer = (route.goal, route.status_raw, route.count, route.length_m.to_bits());
        if route.request > 0 && last_answer != Some(answer) {
            let ids: Vec<u32> = route.points().iter().map(|p| p.id).collect();
            tracing::info!(tick, goal = route.goal, status = ?route.status(), ?ids, length_m = route.length_m, "route");
            last_answer = Some(answer);
        }
        route.header = Header::at(tick, pose.header.stamp_ns);
        routes.publish(route)?;
        Ok::<_, HarnessError>(Flow::Wait)
    })?;
    Ok(())
}
