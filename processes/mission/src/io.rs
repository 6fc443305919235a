//! `pico-mission` as a process: features, pose and scan of tick k in, the
//! drive target of tick k and every announcement out.

use crate::escape::{EscapeConfig, EscapeMission};
use pico_harness::stage::{Need, Stage, Wake};
use pico_harness::{HarnessError, Node, NodeArgs, Publisher, Wiring};
use pico_ipc_types::{AlertKind, Header, LiveGeneration, MissionState, topics};

/// Ticks after its stamp at which a supervisor's "recover" warning acts
/// (0.5 s). The chart's own no-stall guard (`unstick-after-s`, 12 s) acts
/// first and deterministically; the warning (15 s) is the backstop for when
/// that guard did not get PICO moving, and in lockstep acts at a fixed tick
/// whenever the supervisor is less than this far behind the ring.
pub const ALERT_DELAY_TICKS: u64 = 15;

/// Declares the escape chart's stage on `w` and returns its step: the
/// newest features, with the pose computed from them and the scan they were
/// found in, turned into a drive target.
pub fn escape_stage<W: Wiring>(
    w: &mut W,
    cfg: &EscapeConfig,
) -> Result<impl FnMut() -> Result<(), HarnessError> + use<W>, HarnessError> {
    let mut features = Stage::newest(w, &topics::FEATURES)?;
    let mut live = LiveGeneration::new();
    let poses = features.latest_keeping(w, &topics::POSE, Wake::Wakes, move |p| live.follow(p))?;
    let scans = features.latest(w, &topics::PERCEPTION_SCAN, Wake::Quiet)?;
    let mut targets = w.publisher(&topics::DRIVE_TARGET)?;
    let mut states = w.publisher(&topics::MISSION_STATE)?;
    let mut mission = EscapeMission::new(cfg.clone());
    mission
        .chart
        .say("I am PICO. I will find the way out of this room.");
    Ok(move || {
        while let Some((tick, f)) = features.next_tick()? {
            let (Some(p), Some(s)) = (poses.get(), scans.get()) else {
                continue;
            };
            let t_s = s.header.stamp_s();
            let out = mission.step(&p, &f, &s, t_s);
            publish_said(
                &mut mission.chart.said,
                Header::at(tick, s.header.stamp_ns),
                &mut states,
            )?;
            let mut target = out.target;
            target.header = Header::at(tick, s.header.stamp_ns);
            targets.publish(target)?;
        }
        Ok(())
    })
}

/// Runs the escape chart until stopped.
pub fn run_escape(args: &NodeArgs, cfg: &EscapeConfig) -> Result<(), HarnessError> {
    let mut node = Node::new(args, topics::roles::MISSION)?;
    let step = escape_stage(&mut node, cfg)?;
    node.run_stage(step)?;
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

/// How many of the planner's routes the mission keeps for the backward edge.
const ROUTES_KEPT: usize = 4;

/// Declares the hospital chart's stage on `w` and returns its step: the
/// newest pose, with the scan it was computed from and the planner's route
/// of the tick before, turned into the goal, then the drive target, and
/// every announcement.
pub fn hospital_stage<'s, W: Wiring>(
    w: &mut W,
    mut mission: crate::hospital::HospitalMission,
    setup: &'s HospitalSetup,
) -> Result<impl FnMut() -> Result<(), HarnessError> + use<'s, W>, HarnessError> {
    let mut live = LiveGeneration::new();
    let mut poses = Stage::newest(w, &topics::POSE)?.keeping(move |p| live.follow(p));
    let scans = poses.latest(w, &topics::PERCEPTION_SCAN, Wake::Quiet)?;
    let tracks = poses.latest(w, &topics::TRACKS, Wake::Quiet)?;
    // The planner is kept off the critical path of a tick: tick k uses the
    // route of tick k-1 (already there, as it answered pose k-1), while the
    // planner works on pose k beside the mission. Keeping the last routes
    // lets tick k pick exactly k-1 even when route k is in too.
    let routes = poses.previous(
        w,
        &topics::ROUTE,
        ROUTES_KEPT,
        Wake::Wakes,
        Need::OfTickBefore,
    )?;
    let alerts = poses.stamped(w, &topics::ALERT, ALERT_DELAY_TICKS)?;
    let mut goals = w.publisher(&topics::GOAL)?;
    let mut targets = w.publisher(&topics::DRIVE_TARGET)?;
    let mut states = w.publisher(&topics::MISSION_STATE)?;
    mission
        .chart
        .say("I am PICO. I will visit the cabinets in order.");
    Ok(move || {
        while let Some((tick, p)) = poses.next_tick()? {
            let Some(s) = scans.get() else { continue };
            let route = routes.for_tick(tick);
            let t_s = s.header.stamp_s();
            for a in alerts.due(tick) {
                if a.kind() == Ok(AlertKind::Standstill) {
                    mission.alerted(&p, &s, a.standstill_s, t_s);
                }
            }
            match tracks.get() {
                Some(t) if t.header.tick == s.header.tick => {
                    tracing::debug!(tick, tracks = ?t.tracks(), "tracks");
                    mission.see_tracks(t.tracks());
                }
                _ => mission.see_tracks(&[]),
            }
            let out = mission.step(&p, &s, route.as_ref(), t_s);
            let header = Header::at(tick, s.header.stamp_ns);
            publish_said(&mut mission.chart.said, header, &mut states)?;
            if let Some(c) = out.snapshot {
                save_snapshot(setup, c, &s, &p, route.as_ref(), t_s);
            }
            let mut goal = out.goal;
            goal.header = header;
            goals.publish(goal)?;
            let mut target = out.target;
            target.header = header;
            targets.publish(target)?;
        }
        Ok(())
    })
}

/// Runs the hospital chart until stopped ([`hospital_stage`]).
pub fn run_hospital(
    args: &NodeArgs,
    mission: crate::hospital::HospitalMission,
    setup: &HospitalSetup,
) -> Result<(), HarnessError> {
    let mut node = Node::new(args, topics::roles::MISSION)?;
    let step = hospital_stage(&mut node, mission, setup)?;
    node.run_stage(step)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use pico_harness::{ClockMode, MemoryBus};

    #[test]
    fn the_stages_are_wired_as_the_ring_declares() {
        let mut bus = MemoryBus::new(ClockMode::Lockstep);
        let _step = escape_stage(&mut bus, &EscapeConfig::default()).unwrap();
        bus.matches_spec("mission (escape)").unwrap();
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../maps");
        let map = pico_world::Map::load(&dir.join("hospital-2019.json")).unwrap();
        let pm =
            pico_world::PointMap::load(&dir.join("hospital-2019.points.json"), Some(&map)).unwrap();
        let mission = crate::hospital::HospitalMission::new(
            crate::hospital::HospitalConfig::default(),
            &map,
            &pm,
            &[0],
        )
        .unwrap();
        let setup = HospitalSetup { map, out_dir: None };
        let mut bus = MemoryBus::new(ClockMode::Lockstep);
        let _step = hospital_stage(&mut bus, mission, &setup).unwrap();
        bus.matches_spec("mission (hospital)").unwrap();
    }
}
