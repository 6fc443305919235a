//! `pico-mission` as a process: features, pose and scan of tick k in, the
//! drive target of tick k and every announcement out.

use crate::escape::{EscapeConfig, EscapeMission};
use pico_harness::lockstep::{Previous, StampedInbox, TickGate};
use pico_harness::{Flow, HarnessError, Node, NodeArgs, Publisher};
use pico_ipc_types::{AlertKind, Header, MissionState, topics};

/// Ticks after its stamp at which a supervisor's "recover" warning acts
/// (0.5 s). The chart's own no-stall guard (`unstick-after-s`, 12 s) acts
/// first and deterministically; the warning (15 s) is the backstop for when
/// that guard did not get PICO moving, and in lockstep acts at a fixed tick
/// whenever the supervisor is less than this far behind the ring.
pub const ALERT_DELAY_TICKS: u64 = 15;

/// Runs the escape chart until stopped.
pub fn run_escape(args: &NodeArgs, cfg: &EscapeConfig) -> Result<(), HarnessError> {
    let mut node = Node::new(args, topics::roles::MISSION)?;
    let mut features = node.subscribe(&topics::FEATURES)?;
    let mut poses = node.subscribe(&topics::POSE)?;
    let mut live = pico_ipc_types::LiveGeneration::new();
    let mut scans = node.subscribe_quiet(&topics::PERCEPTION_SCAN)?;
    let mut targets = node.publisher(&topics::DRIVE_TARGET)?;
    let mut states = node.publisher(&topics::MISSION_STATE)?;
    let clock = node.clock();
    let mut gate = TickGate::new();
    let mut mission = EscapeMission::new(cfg.clone());
    let mut announced = false;
    node.run(|_wake| {
        features.refresh()?;
        poses.refresh_with(|p| live.follow(p))?;
        scans.refresh()?;
        let (Some(f), Some(p), Some(s)) = (features.latest(), poses.latest(), scans.latest())
        else {
            return Ok(Flow::Wait);
        };
        let Some(tick) = gate.ready(
            clock,
            Some(f.header.tick),
            &[Some(p.header.tick), Some(s.header.tick)],
        ) else {
            return Ok(Flow::Wait);
        };
        let t_s = s.header.stamp_s();
        if !announced {
            announced = true;
            mission
                .chart
                .say("I am PICO. I will find the way out of this room.");
        }
        let out = mission.step(p, f, s, t_s);
        publish_said(
            &mut mission.chart.said,
            Header::at(tick, s.header.stamp_ns),
            &mut states,
        )?;
        let mut target = out.target;
        target.header = Header::at(tick, s.header.stamp_ns);
        targets.publish(target)?;
        Ok::<_, HarnessError>(Flow::Wait)
    })?;
    Ok(())
}

/// Publishes (and logs) what a chart said this tick, stamped with `header`.
fn publish_said(
    said: &mut Vec<MissionState>,
    header: Header,
    states: &mut Publisher<MissionState>,
) -> Result<(), HarnessError> {
    for mut m in said.drain(..) {
        m.header = header;
        tracing::info!(tick = header.tick, "{} → {}: {}", m.from, m.to, m.text);
        states.publish(m)?;
    }
    Ok(())
}

/// Saves `cabinet-N.svg` (map, scan, pose, route) into the output folder, if
/// there is one; a failure is logged, never fatal.
fn save_snapshot(
    setup: &HospitalSetup,
    cabinet: u32,
    scan: &pico_ipc_types::ConditionedScan,
    pose: &pico_ipc_types::Pose,
    route: Option<&pico_ipc_types::Route>,
    t_s: f64,
) {
    let Some(dir) = &setup.out_dir else { return };
    let points: Vec<pico_world::Vec2> = route
        .map(|r| {
            r.points()
                .iter()
                .map(|q| pico_world::Vec2::new(q.x_m.into(), q.y_m.into()))
                .collect()
        })
        .unwrap_or_default();
    let title = format!("PICO at cabinet {cabinet}, t = {t_s:.1} s");
    let svg = crate::snapshot::draw(&setup.map, scan, pose, &points, &title);
    let path = dir.join(format!("cabinet-{cabinet}.svg"));
    match std::fs::create_dir_all(dir).and_then(|()| std::fs::write(&path, svg)) {
        Ok(()) => tracing::info!(path = %path.display(), "snapshot saved"),
        Err(e) => tracing::warn!(path = %path.display(), "cannot save the snapshot: {e}"),
    }
}

/// Where the hospital chart finds the map and saves its snapshots.
#[derive(Debug, Clone)]
pub struct HospitalSetup {
    /// The map, for the snapshots.
    pub map: pico_world::Map,
    /// Snapshots go here (none when `None`).
    pub out_dir: Option<std::path::PathBuf>,
}

/// Runs the hospital chart until stopped: pose, scan and route of tick k in;
/// the goal, then the drive target of tick k, and every announcement out.
pub fn run_hospital(
    args: &NodeArgs,
    mut mission: crate::hospital::HospitalMission,
    setup: &HospitalSetup,
) -> Result<(), HarnessError> {
    let mut node = Node::new(args, topics::roles::MISSION)?;
    let mut poses = node.subscribe(&topics::POSE)?;
    let mut live = pico_ipc_types::LiveGeneration::new();
    let mut scans = node.subscribe_quiet(&topics::PERCEPTION_SCAN)?;
    let mut routes = node.subscribe(&topics::ROUTE)?;
    let mut alerts = node.subscribe_quiet(&topics::ALERT)?;
    let mut standstills = StampedInbox::new(ALERT_DELAY_TICKS);
    let mut goals = node.publisher(&topics::GOAL)?;
    let mut targets = node.publisher(&topics::DRIVE_TARGET)?;
    let mut states = node.publisher(&topics::MISSION_STATE)?;
    let clock = node.clock();
    let mut gate = TickGate::new();
    let mut announced = false;
    // The planner is kept off the critical path of a tick: tick k uses the
    // route of tick k-1 (already there, as it answered pose k-1), while the
    // planner works on pose k beside the mission. Keeping the last routes
    // lets tick k pick exactly k-1 even when route k is in too.
    let mut routes_before = Previous::<pico_ipc_types::Route>::new(4);
    node.run(|_wake| {
        poses.refresh_with(|p| live.follow(p))?;
        scans.refresh()?;
        while let Some(r) = routes.receive()? {
            routes_before.push(*r);
        }
        while let Some(a) = alerts.receive()? {
            if a.kind() == Ok(AlertKind::Standstill) {
                let late = standstills.late();
                standstills.push(a.header.tick, gate.last(), a.standstill_s);
                if standstills.late() > late {
                    tracing::warn!(
                        tick = a.header.tick,
                        "a standstill alert came after the tick it was due at: it acts now"
                    );
                }
            }
        }
        let (Some(p), Some(s)) = (poses.latest(), scans.latest()) else {
            return Ok(Flow::Wait);
        };
        // Ready for tick k once a route of tick k-1 or later exists.
        let route_ready = routes_before.ready_for();
        let Some(tick) = gate.ready(
            clock,
            Some(p.header.tick),
            &[Some(s.header.tick), route_ready],
        ) else {
            return Ok(Flow::Wait);
        };
        let route = routes_before.for_tick(clock, tick).copied();
        let t_s = s.header.stamp_s();
        if !announced {
            announced = true;
            mission
                .chart
                .say("I am PICO. I will visit the cabinets in order.");
        }
        for still_s in standstills.due(tick) {
            mission.alerted(p, s, still_s, t_s);
        }
        let out = mission.step(p, s, route.as_ref(), t_s);
        let header = Header::at(tick, s.header.stamp_ns);
        publish_said(&mut mission.chart.said, header, &mut states)?;
        if let Some(c) = out.snapshot {
            save_snapshot(setup, c, s, p, route.as_ref(), t_s);
        }
        let mut goal = out.goal;
        goal.header = header;
        goals.publish(goal)?;
        let mut target = out.target;
        target.header = header;
        targets.publish(target)?;
        Ok::<_, HarnessError>(Flow::Wait)
    })?;
    Ok(())
}
