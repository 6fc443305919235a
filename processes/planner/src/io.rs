//! `pico-planner` as a process: the pose of tick k in, the route of tick k out,
//! answering the mission's goal of tick k-1 (the backward edge of the
//! pipeline). Every pose tick is answered, in order, so that in lockstep the
//! mission, which uses the route of the tick before its own, always finds it;
//! the planner then works beside the mission instead of before it.

use crate::route_for;
use pico_harness::lockstep::{Previous, TickGate};
use pico_harness::{Flow, HarnessError, Node, NodeArgs};
use pico_ipc_types::{Header, LiveGeneration, MissionGoal, topics};
use pico_world::PointMap;

/// Runs the planner until stopped.
pub fn run(args: &NodeArgs, pm: &PointMap) -> Result<(), HarnessError> {
    let mut node = Node::new(args, topics::roles::PLANNER)?;
    let mut poses = node.subscribe(&topics::POSE)?;
    let mut live = LiveGeneration::new();
    // Quiet: the goal of tick k-1 was sent before pose k was computed.
    let mut goals = node.subscribe_quiet(&topics::GOAL)?;
    let mut routes = node.publisher(&topics::ROUTE)?;
    let clock = node.clock();
    let mut gate = TickGate::new();
    let mut goals_before = Previous::<MissionGoal>::new(16);
    let mut last_answer = None;
    node.run(|_wake| {
        while let Some(pose) = poses.receive()? {
            // The goals after the pose: every goal published before it (the
            // mission's goal of tick k-1 comes before pose k) is in now,
            // however late this wake-up ran.
            while let Some(g) = goals.receive()? {
                goals_before.push(*g);
            }
            if !live.follow(&pose) {
                continue;
            }
            let Some(tick) = gate.ready(clock, Some(pose.header.tick), &[]) else {
                continue;
            };
            // The goal of the tick before (in real time, else the newest).
            let goal = goals_before.for_tick(clock, tick);
            let mut route = route_for(pm, goal, &pose);
            let answer = (route.goal, route.status_raw, route.count, route.length_m.to_bits());
            if route.request > 0 && last_answer != Some(answer) {
                let ids: Vec<u32> = route.points().iter().map(|p| p.id).collect();
                tracing::info!(tick, goal = route.goal, status = ?route.status(), ?ids, length_m = route.length_m, "route");
                last_answer = Some(answer);
            }
            route.header = Header::at(tick, pose.header.stamp_ns);
            routes.publish(route)?;
        }
        Ok::<_, HarnessError>(Flow::Wait)
    })?;
    Ok(())
}
