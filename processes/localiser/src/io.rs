//! `pico-localiser` as a process.

use crate::seed::{LiveSeed, Seed};
use crate::{MapLocaliser, odometry_pose};
use pico_harness::lockstep::TickGate;
use pico_harness::{Flow, HarnessError, Node, NodeArgs};
use pico_ipc_types::{ConditionedOdometry, Header, Pose, topics};
use pico_world::{Pose2, Vec2};

/// Runs the `odometry` variant until stopped: one pose per odometry tick.
pub fn run_odometry(args: &NodeArgs, generation: u32) -> Result<(), HarnessError> {
    let mut node = Node::new(args, topics::roles::LOCALISER)?;
    let mut odometry = node.subscribe(&topics::PERCEPTION_ODOMETRY)?;
    let mut poses = node.publisher(&topics::POSE)?;
    let mut last = None;
    node.run(|_wake| {
        while let Some(o) = odometry.receive()? {
            if last.is_some_and(|t| o.header.tick <= t) {
                continue;
            }
            last = Some(o.header.tick);
            poses.publish(odometry_pose(&o, generation))?;
        }
        Ok::<_, HarnessError>(Flow::Wait)
    })?;
    Ok(())
}

fn odometry_pose2(o: &ConditionedOdometry) -> Pose2 {
    Pose2::new(o.x_m, o.y_m, o.yaw_rad)
}

/// Runs a map localiser until stopped: one pose per features tick, after the
/// odometry and the scan of the same tick. `mission/initial-pose` re-seeds it.
/// With `live_seed` (a hot swap's replacement) it first starts from the
/// running localiser's pose ([`crate::seed`]).
pub fn run_map(
    args: &NodeArgs,
    generation: u32,
    live_seed: bool,
    loc: &mut dyn MapLocaliser,
) -> Result<(), HarnessError> {
    let mut node = Node::new(args, topics::roles::LOCALISER)?;
    let mut features = node.subscribe(&topics::FEATURES)?;
    // The features wake it; perception sent the scan and the odometry they
    // were found in before them, and the mission its re-seeds ticks before.
    let mut scans = node.subscribe_quiet(&topics::PERCEPTION_SCAN)?;
    let mut odometry = node.subscribe_quiet(&topics::PERCEPTION_ODOMETRY)?;
    let mut initial = node.subscribe_quiet(&topics::INITIAL_POSE)?;
    let mut poses = node.publisher(&topics::POSE)?;
    let mut seeding = if live_seed {
        Some((
            LiveSeed::new(generation),
            node.subscribe_quiet(&topics::POSE)?,
        ))
    } else {
        None
    };
    let clock = node.clock();
    let mut gate = TickGate::new();
    let mut odo_now = Pose2::default();
    node.run(|_wake| {
        // Odometry runs ahead of (or level with) the features; use each in order.
        features.refresh()?;
        scans.refresh()?;
        // After the features: a re-seed sent at tick k (before the features
        // of k+1) is in by the time those are, however late this wake-up ran.
        while let Some(i) = initial.receive()? {
            let yaw = (i.yaw_known == 1).then_some(i.yaw_rad);
            tracing::info!(x = i.x_m, y = i.y_m, ?yaw, "re-seeded");
            loc.reset(Vec2::new(i.x_m, i.y_m), yaw);
        }
        let want = features.latest().map(|f| f.header.tick);
        let mut odo_tick = odometry.latest().map(|o| o.header.tick);
        while odo_tick.is_none_or(|t| want.is_some_and(|w| t < w)) {
            let Some(o) = odometry.receive()? else { break };
            odo_now = odometry_pose2(&o);
            loc.odometry(odo_now);
            odo_tick = Some(o.header.tick);
        }
        let (Some(f), Some(s)) = (features.latest(), scans.latest()) else {
            return Ok(Flow::Wait);
        };
        let Some(tick) = gate.ready(clock, Some(f.header.tick), &[odo_tick, Some(s.header.tick)])
        else {
            return Ok(Flow::Wait);
        };
        if let Some((seed, live)) = seeding.as_mut() {
            while let Some(p) = live.receive()? {
                seed.observe(&p);
            }
            match seed.decide(tick) {
                Seed::Wait => return Ok(Flow::Wait),
                Seed::From(p) => {
                    tracing::info!(
                        tick,
                        from_generation = p.generation,
                        pose_tick = p.header.tick,
                        x = p.x_m,
                        y = p.y_m,
                        yaw = p.yaw_rad,
                        "seeded from the live pose"
                    );
                    loc.seed(
                        Pose2::new(p.x_m, p.y_m, p.yaw_rad),
                        Some(Pose2::new(p.odom_x_m, p.odom_y_m, p.odom_yaw_rad)),
                    );
                    // Carried from the pose's tick to this one.
                    loc.odometry(odo_now);
                }
                Seed::Keep => {
                    tracing::info!(tick, "no live pose to start from; keeps the given seed");
                }
            }
            seeding = None;
        }
        let before = loc.estimate().1;
        loc.observe(f, s);
        let (p, status, xy_std) = loc.estimate();
        if status != before {
            tracing::info!(
                tick,
                ?before,
                ?status,
                x = p.p.x,
                y = p.p.y,
                yaw = p.yaw,
                "status"
            );
        }
        let mut out = Pose::new(p.p.x, p.p.y, p.yaw, status);
        out.header = Header::at(tick, f.header.stamp_ns);
        out.xy_std_m = xy_std as f32;
        out.yaw_std_rad = 0.01;
        out.localiser_id = loc.id();
        out.generation = generation;
        (out.odom_x_m, out.odom_y_m, out.odom_yaw_rad) = (odo_now.p.x, odo_now.p.y, odo_now.yaw);
        poses.publish(out)?;
        Ok::<_, HarnessError>(Flow::Wait)
    })?;
    Ok(())
}
