//! Unit tests of the hospital chart, without shared memory.
use super::*;
use pico_ipc_types::{Beam, Header, RoutePoint, RouteStatus};
use pico_world::Pose2;
use std::path::Path;

fn mission(cabinets: &[u32]) -> HospitalMission {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../maps");
    let map = Map::load(&dir.join("hospital-2019.json")).unwrap();
    let pm = PointMap::load(&dir.join("hospital-2019.points.json"), Some(&map)).unwrap();
    HospitalMission::new(HospitalConfig::default(), &map, &pm, cabinets).unwrap()
}

fn pose(x: f64, y: f64, yaw: f64) -> Pose {
    Pose::new(x, y, yaw, LocaliserStatus::Tracking)
}

/// A scan with a wall across the way `ahead_m` in front (or nothing).
fn scan(ahead_m: Option<f32>) -> Box<ConditionedScan> {
    let mut s = Box::new(ConditionedScan::new(Header::default()));
    if let Some(d) = ahead_m {
        for k in -20..=20 {
            let y = k as f32 * 0.03;
            s.push(Beam {
                x_m: d,
                y_m: y,
                range_m: d.hypot(y),
                index: (500 + k) as u32,
            });
        }
    }
    s
}

/// A scan of a narrow thing `ahead_m` in front: 11 points `spacing_m` apart
/// across PICO's axis.
fn narrow_thing(ahead_m: f32, spacing_m: f32) -> Box<ConditionedScan> {
    let mut s = scan(None);
    for k in -5..=5 {
        let y = k as f32 * spacing_m;
        s.push(Beam {
            x_m: ahead_m,
            y_m: y,
            range_m: ahead_m.hypot(y),
            index: (500 + k) as u32,
        });
    }
    s
}

/// Everything the chart said, in order.
fn said(m: &HospitalMission) -> Vec<String> {
    m.chart
        .said
        .iter()
        .map(|s| s.text.as_str().to_owned())
        .collect()
}

/// Asserts that the chart said something starting with `prefix`.
fn assert_said(m: &HospitalMission, prefix: &str) {
    assert!(
        said(m).iter().any(|s| s.starts_with(prefix)),
        "{prefix:?} not in {:?}",
        said(m)
    );
}

fn route(m: &HospitalMission, ids: &[(u32, f32, f32)]) -> Route {
    let mut r = Route::new(Header::default());
    r.request = m.goal.request;
    r.goal = m.goal.goal;
    r.status_raw = RouteStatus::Found.raw();
    r.count = ids.len() as u32;
    for (slot, &(id, x, y)) in r.points.iter_mut().zip(ids) {
        *slot = RoutePoint { id, x_m: x, y_m: y };
    }
    r
}

/// At point 14 facing point 15 (the door on 14-15 ahead), cabinet 1 wanted.
fn at_the_door() -> (HospitalMission, Pose, Route) {
    let mut m = mission(&[1]);
    let p = pose(1.25, 2.7, -std::f64::consts::FRAC_PI_2);
    m.step(&p, &scan(None), None, 0.0);
    assert_eq!(m.chart.state(), State::Plan);
    assert_eq!(m.goal.goal, 1, "the cabinet's point");
    let r = route(&m, &[(14, 1.25, 2.7), (15, 1.25, 1.5), (1, 0.4, 0.8)]);
    m.step(&p, &scan(None), Some(&r), 0.1);
    assert_eq!(m.chart.state(), State::Drive, "{:?}", m.chart.said);
    (m, p, r)
}

#[test]
fn a_blocked_way_is_waited_on_then_reported_and_the_route_asked_again() {
    let (mut m, p, r) = at_the_door();
    let door = scan(Some(0.55));
    let out = m.step(&p, &door, Some(&r), 0.2);
    assert_eq!(m.chart.state(), State::Wait);
    assert_eq!(out.target.mode(), Ok(DriveMode::Halt));
    // Still closed 4 s later: reported, and a new request without it.
    let before = m.goal.request;
    let mut t = 0.2;
    while m.chart.state() == State::Wait && t < 10.0 {
        t += 1.0 / 30.0;
        m.step(&p, &door, Some(&r), t);
    }
    assert!(
        (t - 0.2 - HospitalConfig::default().blocked_wait_s).abs() < 0.1,
        "reported after {t} s"
    );
    assert_eq!(m.chart.state(), State::Plan);
    assert_eq!(m.blocked(), &[[14, 15]]);
    assert!(m.goal.request > before);
    assert_eq!(m.goal.blocked(), &[[14, 15]]);
    let said = said(&m);
    assert!(
        said.iter().any(|s| s == "path 14-15 is blocked"),
        "{said:?}"
    );
}

#[test]
fn a_way_that_clears_is_driven_on() {
    let (mut m, p, r) = at_the_door();
    m.step(&p, &scan(Some(0.5)), Some(&r), 0.2);
    assert_eq!(m.chart.state(), State::Wait);
    // A person walked through: clear for half a second, then on.
    for k in 1..=20 {
        m.step(&p, &scan(None), Some(&r), 0.2 + f64::from(k) / 30.0);
    }
    assert_eq!(m.chart.state(), State::Drive);
    assert!(m.blocked().is_empty());
}

#[test]
fn the_same_way_blocked_again_gets_pico_unstuck_instead_of_looping() {
    let (mut m, p, r) = at_the_door();
    let door = scan(Some(0.55));
    let mut t = 0.2;
    while m.chart.state() != State::Plan || t < 1.0 {
        t += 1.0 / 30.0;
        m.step(&p, &door, Some(&r), t);
    }
    // A route over the same path again (as a confused planner might give).
    let again = route(&m, &[(14, 1.25, 2.7), (15, 1.25, 1.5), (1, 0.4, 0.8)]);
    t += 0.1;
    m.step(&p, &scan(None), Some(&again), t);
    while m.chart.state() != State::Unstick && t < 30.0 {
        t += 1.0 / 30.0;
        m.step(&p, &door, Some(&again), t);
    }
    assert_eq!(m.chart.state(), State::Unstick);
    // It turns away from the door, to an open side.
    let out = m.step(&p, &door, Some(&again), t + 0.1);
    assert_eq!(out.target.mode(), Ok(DriveMode::Face));
    let off = wrap_angle(out.target.yaw_rad - p.yaw_rad).abs();
    assert!(off > 0.85, "{off}");
}

#[test]
fn unknown_cabinets_are_refused() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../maps");
    let map = Map::load(&dir.join("hospital-2019.json")).unwrap();
    let pm = PointMap::load(&dir.join("hospital-2019.points.json"), Some(&map)).unwrap();
    let e = HospitalMission::new(HospitalConfig::default(), &map, &pm, &[0, 9]).unwrap_err();
    assert_eq!(e, HospitalError::UnknownCabinet(9));
    assert_eq!(
        HospitalMission::new(HospitalConfig::default(), &map, &pm, &[]).unwrap_err(),
        HospitalError::NoCabinets
    );
}

#[test]
fn the_supervisor_s_standstill_alert_gets_pico_out_unless_it_stands_on_purpose() {
    let (mut m, p, _) = at_the_door();
    m.alerted(&p, &scan(Some(0.5)), 15.2, 1.0);
    assert_eq!(m.chart.state(), State::Unstick);
    let said = said(&m);
    assert!(
        said.iter()
            .any(|t| t.contains("the supervisor says PICO has stood still for 15.2 s")),
        "{said:?}"
    );
    // Announcing stands still on purpose: the alert changes nothing.
    m.chart.go(State::Announce, "test", 2.0);
    m.alerted(&p, &scan(None), 15.0, 2.5);
    assert_eq!(m.chart.state(), State::Announce);
}

/// The chart reports the way blocked after waiting on `blocked` at the door.
fn reported(m: &mut HospitalMission, p: &Pose, r: &Route, blocked: &ConditionedScan) -> f64 {
    let mut t = 0.2;
    m.step(p, blocked, Some(r), t);
    while m.chart.state() == State::Wait && t < 10.0 {
        t += 1.0 / 30.0;
        m.step(p, blocked, Some(r), t);
    }
    assert_eq!(m.chart.state(), State::Plan, "{:?}", said(m));
    t
}

fn unreachable(m: &HospitalMission) -> Route {
    let mut r = route(m, &[]);
    r.status_raw = RouteStatus::Unreachable.raw();
    r
}

#[test]
fn a_door_seen_closed_stays_blocked_when_every_way_is_tried_again() {
    let (mut m, p, r) = at_the_door();
    // The map's closed door (y = 2.1) across the way, 0.58 m ahead.
    let t = reported(&mut m, &p, &r, &scan(Some(0.58)));
    assert!(
        said(&m)
            .iter()
            .any(|s| s == "the door on path 14-15 is closed"),
        "{:?}",
        said(&m)
    );
    // Every way blocked: the door is not forgotten.
    let before = m.goal.request;
    m.step(&p, &scan(None), Some(&unreachable(&m)), t + 0.1);
    assert_eq!(m.blocked(), &[[14, 15]]);
    assert!(m.goal.request > before, "the route is asked again");
    assert_eq!(m.goal.blocked(), &[[14, 15]]);
}

#[test]
fn something_that_is_not_a_door_is_tried_again_when_every_way_is() {
    let (mut m, p, r) = at_the_door();
    // A narrow thing 0.4 m ahead, before the door: not the door's line.
    let thing = narrow_thing(0.4, 0.03);
    let t = reported(&mut m, &p, &r, &thing);
    assert!(
        !said(&m).iter().any(|s| s.contains("is closed")),
        "{:?}",
        said(&m)
    );
    m.step(&p, &scan(None), Some(&unreachable(&m)), t + 0.1);
    assert!(m.blocked().is_empty(), "{:?}", m.blocked());
}

#[test]
fn lost_after_turning_in_place_pico_moves_to_see_more_and_finishes_the_move() {
    let (mut m, p, r) = at_the_door();
    // Lost, and turning in place (as Relocalise has drive do).
    let lost = |t: f64| Pose::new(p.x_m, p.y_m, p.yaw_rad + 0.5 * t, LocaliserStatus::Lost);
    let mut t = 0.2;
    m.step(&lost(t), &scan(None), Some(&r), t);
    assert_eq!(m.chart.state(), State::Relocalise);
    // Turning in place for twice the unstick time shows the localiser too
    // little: PICO moves instead...
    let limit = 2.0 * m.cfg.unstick_after_s;
    while m.chart.state() == State::Relocalise && t < limit + 1.0 {
        t += 1.0 / 30.0;
        m.step(&lost(t), &scan(None), Some(&r), t);
    }
    assert_eq!(m.chart.state(), State::Unstick, "{:?}", said(&m));
    assert!(t > limit, "after {t} s");
    // ... and the move is not cut short because the pose is still lost.
    let start = t;
    while t < start + 3.9 {
        t += 1.0 / 30.0;
        m.step(&lost(start), &scan(None), Some(&r), t);
        assert_eq!(m.chart.state(), State::Unstick, "at {t} s: {:?}", said(&m));
    }
}

/// Driving the leg `from` → `to` (ids and places), PICO at `from` facing
/// `yaw`, with cabinet `cabinet` (whose point ends the route) wanted.
fn driving(
    cabinet: u32,
    from: (u32, f32, f32),
    to: (u32, f32, f32),
    yaw: f64,
) -> (HospitalMission, Pose, Route) {
    let mut m = mission(&[cabinet]);
    let p = pose(f64::from(from.1), f64::from(from.2), yaw);
    m.step(&p, &scan(None), None, 0.0);
    let c = m.known.points[cabinet as usize];
    let r = route(&m, &[from, to, (cabinet, c.x as f32, c.y as f32)]);
    m.step(&p, &scan(None), Some(&r), 0.1);
    assert_eq!(m.chart.state(), State::Drive, "{:?}", said(&m));
    (m, p, r)
}

#[test]
fn a_door_seen_closed_closes_every_way_through_it() {
    // Driving from point 8 to point 9 (cabinet 2 wanted), door 2 (x = 2.6)
    // closed 0.58 m ahead: the backup path 7-9 goes through the same door,
    // so it is closed too, and stays so when every way is tried again.
    // (Point 8 where PICO stands, short of the door.)
    let (mut m, p, r) = driving(2, (8, 3.2, 5.6), (9, 2.0, 5.6), std::f64::consts::PI);
    let t = reported(&mut m, &p, &r, &scan(Some(0.58)));
    assert!(
        said(&m)
            .iter()
            .any(|s| s == "the door on path 8-9 is closed"),
        "{:?}",
        said(&m)
    );
    let through = |b: &[[u32; 2]]| b.contains(&[8, 9]) && b.contains(&[7, 9]);
    assert!(through(m.blocked()), "{:?}", m.blocked());
    assert!(through(m.goal.blocked()), "{:?}", m.goal.blocked());
    m.step(&p, &scan(None), Some(&unreachable(&m)), t + 0.1);
    assert!(through(m.blocked()), "{:?}", m.blocked());
}

/// The laser's view from `p` of a person (a 0.2 m circle) at `centre`: the
/// half of the circle facing PICO, in PICO's frame.
fn person_seen(p: &Pose, centre: Vec2) -> Box<ConditionedScan> {
    let frame = Pose2::new(p.x_m, p.y_m, p.yaw_rad);
    let here = Vec2::new(p.x_m, p.y_m);
    let mut s = scan(None);
    for k in 0..72 {
        let t = f64::from(k) * std::f64::consts::TAU / 72.0;
        let on = centre + Vec2::new(t.cos(), t.sin()) * 0.2;
        if (on - centre).dot(&(here - centre)) <= 0.0 {
            continue;
        }
        let l = frame.to_local(on);
        s.push(Beam {
            x_m: l.x as f32,
            y_m: l.y as f32,
            range_m: l.norm() as f32,
            index: k,
        });
    }
    s
}

#[test]
fn a_person_standing_on_a_corner_of_the_route_is_gone_round_to_the_point_after_it() {
    // Hospital-random seed 22: a person paces 19-18 and has stopped on point
    // 18, the corner where the route turns to 17, held there by PICO beside
    // them. Point 18 cannot be reached, the way to 17 can: PICO goes round
    // the person to 17 instead of reporting 19-18 blocked.
    let mut m = mission(&[1]);
    let p = pose(3.95, 1.9, -2.55);
    m.step(&p, &scan(None), None, 0.0);
    let r = route(
        &m,
        &[
            (18, 3.5, 1.6),
            (17, 2.0, 1.6),
            (15, 1.25, 1.5),
            (1, 0.4, 0.8),
        ],
    );
    m.step(&p, &scan(None), Some(&r), 0.1);
    assert_eq!(m.chart.state(), State::Drive, "{:?}", said(&m));
    let person = Vec2::new(3.5, 1.77);
    let seen = person_seen(&p, person);
    let mut t = 0.2;
    m.step(&p, &seen, Some(&r), t);
    assert_eq!(m.chart.state(), State::Wait, "{:?}", said(&m));
    let mut out = m.step(&p, &seen, Some(&r), t);
    while m.chart.state() == State::Wait && t < 10.0 {
        t += 1.0 / 30.0;
        out = m.step(&p, &seen, Some(&r), t);
    }
    assert_eq!(m.chart.state(), State::Drive, "{:?}", said(&m));
    assert_said(&m, "point 18 is taken; going round it to point 17");
    assert!(m.blocked().is_empty(), "{:?}", m.blocked());
    // The way round keeps PICO's half width from the person, ends at 17.
    let mut way = vec![Vec2::new(p.x_m, p.y_m)];
    way.extend(&m.leg.detour);
    way.push(Vec2::new(2.0, 1.6));
    // Drive is given the way round first, then the route on from 17.
    assert_eq!(out.target.mode(), Ok(DriveMode::Follow));
    let first = out.target.path()[0];
    let first = Vec2::new(f64::from(first[0]), f64::from(first[1]));
    assert!((first - way[1]).norm() < 1e-5, "{first:?} {way:?}");
    for w in way.windows(2).skip(1) {
        for k in 0..=20 {
            let q = w[0] + (w[1] - w[0]) * (f64::from(k) / 20.0);
            assert!(q.metric_distance(&person) > 0.2 + 0.22, "{q:?} in {way:?}");
        }
    }
}

#[test]
fn docking_takes_the_depth_from_the_laser_when_the_pose_is_off() {
    // Docking at cabinet 2, the pose at the stand point, facing the front.
    let mut m = mission(&[2]);
    let stand = m.order.stands[0];
    let p = pose(stand.point.x, stand.point.y, stand.facing);
    m.chart.go(State::Dock, "test", 0.0);
    // The laser sees the front 0.40 m ahead, not 0.27 m: the pose is 13 cm
    // short, and so far out PICO would stand at the region's edge. It
    // drives on, 13 cm nearer the cabinet.
    let out = m.step(&p, &scan(Some(0.40)), None, 0.1);
    assert_eq!(m.chart.state(), State::Dock, "{:?}", said(&m));
    assert_eq!(out.target.mode(), Ok(DriveMode::GoTo));
    let to = Vec2::new(out.target.x_m, out.target.y_m);
    let towards = Vec2::new(stand.facing.cos(), stand.facing.sin());
    assert!(
        ((to - stand.point).dot(&towards) - 0.13).abs() < 1e-3,
        "{to:?}"
    );
    assert!((to - stand.point).norm() < 0.13 + 1e-3);
    // Where the laser agrees, PICO is there and announces.
    m.step(&p, &scan(Some(0.27)), None, 0.2);
    assert_eq!(m.chart.state(), State::Announce, "{:?}", said(&m));
}

#[test]
fn docking_keeps_to_the_pose_when_what_the_laser_sees_ahead_is_not_the_front() {
    // Something 5 cm ahead (a hand, a person) is not the cabinet's front,
    // 27 cm ahead by the pose: the stand point stays where the pose says.
    let mut m = mission(&[2]);
    let stand = m.order.stands[0];
    let p = pose(stand.point.x, stand.point.y, stand.facing);
    m.chart.go(State::Dock, "test", 0.0);
    assert_eq!(m.dock_point(&stand, &p, &scan(Some(0.05))), stand.point);
    // Nor is the laser read while PICO does not yet face the cabinet.
    let turned = pose(stand.point.x, stand.point.y, stand.facing + 0.3);
    assert_eq!(
        m.dock_point(&stand, &turned, &scan(Some(0.40))),
        stand.point
    );
}

#[test]
fn not_localised_after_turning_at_the_start_pico_moves_to_see_more() {
    // Hospital-random seed 55: a cylinder in the start room, and the view
    // from the start shows the corners localiser too little; turning in
    // place for 270 s did not help. After twice the unstick time PICO moves
    // to see more, as when it is lost later.
    let mut m = mission(&[1]);
    let unknown = |t: f64| Pose::new(5.1, 2.4, 0.5 * t, LocaliserStatus::Initialising);
    let limit = 2.0 * m.cfg.unstick_after_s;
    let mut t = 0.0;
    while m.chart.state() == State::Localise && t < limit + 1.0 {
        m.step(&unknown(t), &scan(None), None, t);
        t += 1.0 / 30.0;
    }
    assert_eq!(m.chart.state(), State::Unstick, "{:?}", said(&m));
    assert!(t > limit, "after {t} s");
}

#[test]
fn something_in_the_way_of_a_cabinet_s_approach_is_gone_round_too() {
    // Hospital-corridor-random seed 100: a cylinder between the last point
    // and the place in front of cabinet 0. The approach waits, then goes
    // round it, and stays the approach (the cabinet's point is not driven
    // to), instead of reporting both ways to the cabinet blocked forever.
    let mut m = mission(&[1]);
    let pre = m.order.stands[0].pre;
    let here = Vec2::new(1.25, 1.5);
    let towards = pre - here;
    let p = pose(here.x, here.y, towards.y.atan2(towards.x));
    m.step(&p, &scan(None), None, 0.0);
    let r = route(&m, &[(15, 1.25, 1.5), (1, 0.4, 0.8)]);
    m.step(&p, &scan(None), Some(&r), 0.1);
    assert_eq!(m.chart.state(), State::Approach, "{:?}", said(&m));
    let thing = narrow_thing(0.45, 0.02);
    let mut t = 0.2;
    m.step(&p, &thing, Some(&r), t);
    assert_eq!(m.chart.state(), State::Wait, "{:?}", said(&m));
    while m.chart.state() == State::Wait && t < 10.0 {
        t += 1.0 / 30.0;
        m.step(&p, &thing, Some(&r), t);
    }
    assert_eq!(m.chart.state(), State::Approach, "{:?}", said(&m));
    assert_said(&m, "going round what blocks the way to point 1");
    assert!(m.blocked().is_empty(), "{:?}", m.blocked());
    // The way round leaves the straight line by more than PICO's half width.
    let frame = Pose2::new(p.x_m, p.y_m, p.yaw_rad);
    assert!(
        m.leg
            .detour
            .iter()
            .any(|d| frame.to_local(*d).y.abs() > 0.2),
        "{:?}",
        m.leg.detour
    );
}

#[test]
fn a_route_not_from_a_point_reached_starts_at_the_nearest_point_in_sight() {
    // In the hallway's east passage, beside the box on its path: the start
    // point 4 (the room east of the hallway) is the nearest, 1.0 m away,
    // but through the hallway's wall; point 18 (1.1 m) is in sight.
    let mut m = mission(&[3]);
    let p = pose(4.0, 2.57, 1.0);
    m.step(&p, &scan(None), None, 0.0);
    assert_eq!(m.chart.state(), State::Plan);
    assert_eq!(m.goal.from, 18, "{:?}", m.goal);
    // In the open hall, the nearest point is in sight and is the one.
    let mut m = mission(&[3]);
    m.step(&pose(5.1, 2.6, 0.0), &scan(None), None, 0.0);
    assert_eq!(m.goal.from, 4);
}
