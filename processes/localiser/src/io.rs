//! `pico-localiser` as a process.

use crate::seed::{LiveSeed, Seed};
use crate::{Estimate, MapLocaliser, odometry_pose};
use pico_harness::stage::{Need, Stage, Wake};
use pico_harness::{HarnessError, Node, NodeArgs, Wiring};
use pico_ipc_types::{ConditionedOdometry, Header, Pose, topics};
use pico_world::{Pose2, Vec2};

/// Declares the `odometry` variant's stage on `w` and returns its step: one
/// pose per odometry tick.
pub fn odometry_stage<W: Wiring>(
    w: &mut W,
    generation: u32,
) -> Result<impl FnMut() -> Result<(), HarnessError> + use<W>, HarnessError> {
    let mut odometry = Stage::every(w, &topics::PERCEPTION_ODOMETRY)?;
    let mut poses = w.publisher(&topics::POSE)?;
    Ok(move || {
        while let Some((_, o)) = odometry.next_tick()? {
            poses.publish(odometry_pose(&o, generation))?;
        }
        Ok(())
    })
}

/// Runs the `odometry` variant until stopped.
pub fn run_odometry(args: &NodeArgs, generation: u32) -> Result<(), HarnessError> {
    let mut node = Node::new(args, topics::roles::LOCALISER)?;
    let step = odometry_stage(&mut node, generation)?;
    node.run_stage(step)?;
    Ok(())
}

fn odometry_pose2(o: &ConditionedOdometry) -> Pose2 {
    Pose2::new(o.x_m, o.y_m, o.yaw_rad)
}

/// Declares a map localiser's stage on `w` and returns its step: one pose
/// per features tick, after the odometry and the scan of the same tick.
/// `mission/initial-pose` re-seeds it. With `live_seed` (a hot swap's
/// replacement) it first starts from the running localiser's pose
/// ([`crate::seed`]).
pub fn map_stage<'l, W: Wiring>(
    w: &mut W,
    generation: u32,
    live_seed: bool,
    loc: &'l mut dyn MapLocaliser,
) -> Result<impl FnMut() -> Result<(), HarnessError> + use<'l, W>, HarnessError> {
    let mut features = Stage::newest(w, &topics::FEATURES)?;
    // The features wake it; perception sent the scan and the odometry they
    // were found in before them, and the mission its re-seeds ticks before.
    let scans = features.latest(w, &topics::PERCEPTION_SCAN, Wake::Quiet)?;
    let odometry = features.in_order(w, &topics::PERCEPTION_ODOMETRY, Need::OfTick)?;
    let initial = features.queue(w, &topics::INITIAL_POSE)?;
    let mut seeding = if live_seed {
        Some((LiveSeed::new(generation), features.queue(w, &topics::POSE)?))
    } else {
        None
    };
    let mut poses = w.publisher(&topics::POSE)?;
    let mut odo_now = Pose2::default();
    Ok(move || {
        while let Some((tick, f)) = features.next_tick()? {
            let Some(s) = scans.get() else { continue };
            // A re-seed sent at tick k (before the features of k+1) is in by
            // the time those are, however late this wake-up ran.
            while let Some(i) = initial.next() {
                let yaw = (i.yaw_known == 1).then_some(i.yaw_rad);
                tracing::info!(x = i.x_m, y = i.y_m, ?yaw, "re-seeded");
                loc.reset(Vec2::new(i.x_m, i.y_m), yaw);
            }
            // Odometry runs ahead of (or level with) the features; each is used in order.
            while let Some(o) = odometry.next_up_to(tick) {
                odo_now = odometry_pose2(&o);
                loc.odometry(odo_now);
            }
            if let Some((seed, live)) = seeding.as_mut() {
                while let Some(p) = live.next() {
                    seed.observe(&p);
                }
                match seed.decide(tick) {
                    // Decided on a later tick.
                    Seed::Wait => continue,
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
            let before = loc.estimate().status;
            loc.observe(&f, &s);
            let Estimate {
                pose: p,
                status,
                xy_std_m,
                yaw_std_rad,
            } = loc.estimate();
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
            out.xy_std_m = xy_std_m as f32;
            out.yaw_std_rad = yaw_std_rad as f32;
            out.localiser_id = loc.variant().id();
            out.generation = generation;
            (out.odom_x_m, out.odom_y_m, out.odom_yaw_rad) =
                (odo_now.p.x, odo_now.p.y, odo_now.yaw);
            poses.publish(out)?;
        }
        Ok(())
    })
}

/// Runs a map localiser until stopped ([`map_stage`]).
pub fn run_map(
    args: &NodeArgs,
    generation: u32,
    live_seed: bool,
    loc: &mut dyn MapLocaliser,
) -> Result<(), HarnessError> {
    let mut node = Node::new(args, topics::roles::LOCALISER)?;
    let step = map_stage(&mut node, generation, live_seed, loc)?;
    node.run_stage(step)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use crate::corners::{CornersConfig, CornersLocaliser};
    use pico_harness::{ClockMode, MemoryBus};
    use pico_ipc_types::{ConditionedScan, Features, InitialPose, LocaliserStatus};

    fn odometry(tick: u64, x_m: f64) -> ConditionedOdometry {
        ConditionedOdometry {
            header: Header::at(tick, tick * 33_333_333),
            x_m,
            ..Default::default()
        }
    }

    /// Perception's and detection's outputs of `tick`, in the order they send them.
    fn tick(bus: &MemoryBus, tick: u64, x_m: f64) {
        let header = Header::at(tick, tick * 33_333_333);
        bus.publish(&topics::PERCEPTION_ODOMETRY, odometry(tick, x_m))
            .unwrap();
        bus.publish(&topics::PERCEPTION_SCAN, ConditionedScan::new(header))
            .unwrap();
        bus.publish(&topics::FEATURES, Features::new(header))
            .unwrap();
    }

    #[test]
    fn a_re_seed_sent_before_the_features_is_taken_before_their_tick_s_odometry() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../maps");
        let map = pico_world::Map::load(&dir.join("hospital-2019.json")).unwrap();
        let mut loc = CornersLocaliser::new(CornersConfig::default(), &map, Vec2::new(5.0, 2.5));
        let mut bus = MemoryBus::new(ClockMode::Lockstep);
        let mut step = map_stage(&mut bus, 3, false, &mut loc).unwrap();
        tick(&bus, 1, 0.0);
        step().unwrap();
        let first = bus.take(&topics::POSE);
        assert_eq!(first.len(), 1);
        assert_eq!((first[0].header.tick, first[0].generation), (1, 3));
        // The mission re-seeds PICO at tick 1, facing +y; PICO then drives
        // 0.2 m forward by the odometry of tick 2.
        let mut seed = InitialPose {
            header: Header::at(1, 0),
            x_m: 1.0,
            y_m: 2.0,
            yaw_rad: std::f64::consts::FRAC_PI_2,
            yaw_known: 1,
            ..Default::default()
        };
        seed.xy_std_m = 0.1;
        bus.publish(&topics::INITIAL_POSE, seed).unwrap();
        tick(&bus, 2, 0.2);
        step().unwrap();
        let p = bus.take(&topics::POSE);
        assert_eq!(p.len(), 1);
        assert_eq!(p[0].status(), Ok(LocaliserStatus::Tracking));
        // Re-seeded, then carried on by the drive: 0.2 m along +y.
        assert!((p[0].x_m - 1.0).abs() < 1e-6, "{}", p[0].x_m);
        assert!((p[0].y_m - 2.2).abs() < 1e-6, "{}", p[0].y_m);
        assert!((p[0].odom_x_m - 0.2).abs() < 1e-9);
    }

    #[test]
    fn the_stages_are_wired_as_the_ring_declares() {
        let mut bus = MemoryBus::new(ClockMode::Lockstep);
        let _step = odometry_stage(&mut bus, 1).unwrap();
        bus.matches_spec("localiser (odometry)").unwrap();
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../maps");
        let map = pico_world::Map::load(&dir.join("hospital-2019.json")).unwrap();
        let mut loc = CornersLocaliser::new(CornersConfig::default(), &map, Vec2::new(5.0, 2.5));
        // A hot swap's replacement, which reads every input the spec lists.
        let mut bus = MemoryBus::new(ClockMode::Lockstep);
        let _step = map_stage(&mut bus, 3, true, &mut loc).unwrap();
        bus.matches_spec("localiser (map)").unwrap();
    }
}
