//! Unit tests of the escape chart, without shared memory: synthetic scans
//! and doorway gaps, PICO's pose given tick by tick.
use super::*;
use pico_ipc_types::{Beam, Gap, Header, LocaliserStatus, SCAN_BEAMS};

fn pose(x: f64, y: f64, yaw: f64) -> Pose {
    Pose::new(x, y, yaw, LocaliserStatus::Tracking)
}

/// A scan whose beam at robot-frame angle `a` sees `range(a)` (∞ = nothing).
fn scan(range: impl Fn(f32) -> f32) -> Box<ConditionedScan> {
    let mut s = Box::new(ConditionedScan::new(Header::default()));
    for i in 0..SCAN_BEAMS {
        let a = s.angle_min_rad + i as f32 * s.angle_increment_rad;
        let r = range(a);
        if r.is_finite() {
            s.push(Beam {
                x_m: r * a.cos(),
                y_m: r * a.sin(),
                range_m: r,
                index: i as u32,
            });
        }
    }
    s
}

/// Features with one doorway gap from (x0, y0) to (x1, y1), robot frame.
fn gap(x0: f32, y0: f32, x1: f32, y1: f32) -> Box<Features> {
    let mut f = Box::new(Features::new(Header::default()));
    f.gaps[0] = Gap {
        x0_m: x0,
        y0_m: y0,
        x1_m: x1,
        y1_m: y1,
    };
    f.gap_count = 1;
    f
}

fn nothing() -> Box<Features> {
    Box::new(Features::new(Header::default()))
}

fn said(m: &EscapeMission) -> String {
    m.chart
        .said
        .iter()
        .map(|s| format!("{} → {}: {}", s.from, s.to, s.text))
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn a_doorway_seen_often_enough_is_the_exit_and_pico_heads_for_it() {
    let mut m = EscapeMission::new(EscapeConfig::default());
    let open = scan(|_| 2.0);
    let p = pose(0.0, 0.0, 0.0);
    // Seen once less than needed: PICO keeps turning on the spot.
    for k in 1..m.cfg.exit_sightings {
        let out = m.step(&p, &gap(2.0, -0.4, 2.0, 0.4), &open, k as f64 * 0.1);
        assert_eq!(m.chart.state(), State::Scan);
        assert!(out.target.wz_radps > 0.0 && out.target.vx_mps == 0.0);
    }
    m.step(&p, &gap(2.0, -0.4, 2.0, 0.4), &open, 1.0);
    assert_eq!(m.chart.state(), State::ToDoor, "{}", said(&m));
    assert!(
        said(&m).contains("I see the exit: a 0.80 m wide doorway"),
        "{}",
        said(&m)
    );
    // It drives to the approach point in front of the doorway's middle.
    let out = m.step(&p, &nothing(), &open, 1.1);
    assert_eq!(out.target.mode(), Ok(DriveMode::GoTo));
    let ax = 2.0 - m.cfg.approach_m;
    assert!(
        (out.target.x_m - ax).abs() < 1e-3 && out.target.y_m.abs() < 1e-3,
        "{:?}",
        out.target
    );
}

#[test]
fn a_full_turn_without_a_doorway_falls_back_to_the_wall_follower() {
    let mut m = EscapeMission::new(EscapeConfig::default());
    let walls = scan(|_| 1.5);
    let mut yaw = 0.0;
    let mut k = 0;
    while m.chart.state() == State::Scan {
        k += 1;
        assert!(k < 200, "still scanning after {k} steps");
        yaw = wrap_angle(yaw + 0.1);
        m.step(&pose(0.0, 0.0, yaw), &nothing(), &walls, k as f64 * 0.1);
    }
    assert_eq!(m.chart.state(), State::FindWall, "{}", said(&m));
    assert!(
        said(&m).contains("a full turn showed no doorway"),
        "{}",
        said(&m)
    );
    // About one turn (2π + 0.3 rad) in steps of 0.1 rad.
    assert!((64..=67).contains(&k), "{k}");
}

#[test]
fn a_pico_held_on_the_way_to_the_doorway_backs_out_and_follows_walls_well_within_30_s() {
    let mut m = EscapeMission::new(EscapeConfig::default());
    let open = scan(|_| 2.0);
    let p = pose(0.0, 0.0, 0.0);
    for k in 0..m.cfg.exit_sightings {
        m.step(&p, &gap(2.0, -0.4, 2.0, 0.4), &open, k as f64 * 0.1);
    }
    assert_eq!(m.chart.state(), State::ToDoor);
    // Getting nearer is progress: it goes on past the stall limit…
    let mut t = 0.5;
    for k in 0..12 {
        let nearer = pose(0.12 * k as f64, 0.0, 0.0);
        m.step(&nearer, &nothing(), &open, t);
        t += 1.0;
    }
    assert_eq!(m.chart.state(), State::ToDoor, "{}", said(&m));
    // …standing where it is (a footprint stop on a jamb) is not.
    let held = pose(0.12 * 11.0, 0.0, 0.0);
    let since = t;
    while t < since + APPROACH_TIMEOUT_S - 0.5 {
        m.step(&held, &nothing(), &open, t);
        t += 0.5;
    }
    assert_eq!(m.chart.state(), State::ToDoor);
    m.step(&held, &nothing(), &open, since + APPROACH_TIMEOUT_S + 0.5);
    assert_eq!(m.chart.state(), State::BackOut, "{}", said(&m));
    assert!(said(&m).contains("the doorway could not be reached"));
    let t = since + APPROACH_TIMEOUT_S + 1.0;
    let out = m.step(&held, &nothing(), &open, t);
    assert!(out.target.vx_mps < 0.0, "straight back: {:?}", out.target);
    m.step(&held, &nothing(), &open, t + BACK_OUT_S + 0.5);
    assert_eq!(m.chart.state(), State::FindWall, "{}", said(&m));
}

#[test]
fn the_wall_follower_keeps_the_wall_on_the_right_and_turns_into_an_opening() {
    let cfg = EscapeConfig {
        strategy: Strategy::WallFollower,
        ..EscapeConfig::default()
    };
    let mut m = EscapeMission::new(cfg);
    assert_eq!(m.chart.state(), State::FindWall);
    // Nothing ahead: straight on.
    let out = m.step(&pose(0.0, 0.0, 0.0), &nothing(), &scan(|_| 3.0), 0.0);
    assert!(out.target.vx_mps > 0.0);
    // A wall ahead: turn left by 90° to have it on the right.
    let wall_ahead = scan(|a| if a.abs() < 0.5 { 0.4 } else { 3.0 });
    let out = m.step(&pose(0.0, 0.0, 0.0), &nothing(), &wall_ahead, 0.1);
    assert_eq!(m.chart.state(), State::AlignWall);
    assert!(
        (out.target.yaw_rad - FRAC_PI_2).abs() < 1e-9,
        "{:?}",
        out.target
    );
    // Facing along the wall: follow it.
    let wall_right = scan(|a| {
        if a < -0.3 {
            (0.45 / (-a).sin()).min(3.0)
        } else {
            3.0
        }
    });
    m.step(&pose(0.0, 0.0, FRAC_PI_2), &nothing(), &wall_right, 0.2);
    assert_eq!(m.chart.state(), State::Follow, "{}", said(&m));
    // The wall on the right ends: three ticks of an opening, then past the
    // post, then a right turn into it.
    let opening = scan(|_| 3.0);
    for k in 0..3 {
        m.step(
            &pose(0.0, 0.1 * k as f64, FRAC_PI_2),
            &nothing(),
            &opening,
            0.3 + 0.1 * k as f64,
        );
    }
    assert_eq!(m.chart.state(), State::PastPost, "{}", said(&m));
    m.step(&pose(0.0, 0.6, FRAC_PI_2), &nothing(), &opening, 1.0);
    assert_eq!(m.chart.state(), State::IntoGap, "{}", said(&m));
    let out = m.step(&pose(0.0, 0.6, FRAC_PI_2), &nothing(), &opening, 1.1);
    assert!(
        out.target.yaw_rad.abs() < 1e-9,
        "turns right to face +x: {:?}",
        out.target
    );
}

#[test]
fn the_wall_follower_holds_its_course_when_an_opening_begins_ahead() {
    let cfg = EscapeConfig {
        strategy: Strategy::WallFollower,
        ..EscapeConfig::default()
    };
    let mut m = EscapeMission::new(cfg);
    m.chart.go(State::Follow, "test", 0.0);
    // The wall on the right at 0.45 m, but ahead-right (beyond -1.3 rad)
    // the beams reach far into an opening.
    let opening_ahead = scan(|a| {
        if a < -1.3 {
            (0.45 / (-a).sin()).min(3.0)
        } else if a < -0.9 {
            4.0
        } else {
            3.0
        }
    });
    let out = m.step(&pose(0.0, 0.0, 0.0), &nothing(), &opening_ahead, 0.1);
    assert_eq!(m.chart.state(), State::Follow);
    assert_eq!(
        out.target.wz_radps, 0.0,
        "no turn into the opening: {:?}",
        out.target
    );
    assert!(out.target.vx_mps > 0.0);
}

#[test]
fn stuck_in_the_doorway_pico_approaches_again_then_follows_walls() {
    let mut m = EscapeMission::new(EscapeConfig::default());
    let open = scan(|_| 2.0);
    let p = pose(0.0, 0.0, 0.0);
    for k in 0..m.cfg.exit_sightings {
        m.step(&p, &gap(2.0, -0.4, 2.0, 0.4), &open, k as f64 * 0.1);
    }
    let mut t = 1.0;
    for attempt in 0..=THROUGH_RETRIES {
        // At the approach point: facing the doorway, then no farther.
        let ax = 2.0 - m.cfg.approach_m;
        m.step(&pose(ax, 0.0, 0.0), &nothing(), &open, t);
        assert_eq!(
            m.chart.state(),
            State::Through,
            "attempt {attempt}: {}",
            said(&m)
        );
        t += 0.1;
        m.step(&pose(ax, 0.0, 0.0), &nothing(), &open, t);
        t += THROUGH_TIMEOUT_S + 0.5;
        m.step(&pose(ax, 0.0, 0.0), &nothing(), &open, t);
        // Straight back, then on.
        assert_eq!(m.chart.state(), State::BackOut, "{}", said(&m));
        t += 0.1;
        let out = m.step(&pose(ax, 0.0, 0.0), &nothing(), &open, t);
        assert!(
            out.target.vx_mps < 0.0 && out.target.wz_radps == 0.0,
            "{:?}",
            out.target
        );
        t += BACK_OUT_S + 0.1;
        m.step(&pose(ax - 0.2, 0.0, 0.0), &nothing(), &open, t);
        t += 0.1;
    }
    assert_eq!(m.chart.state(), State::FindWall, "{}", said(&m));
    let said = said(&m);
    assert_eq!(
        said.matches("stuck in the doorway").count(),
        THROUGH_RETRIES as usize,
        "{said}"
    );
    assert!(
        said.contains("the doorway could not be passed: backing out"),
        "{said}"
    );
}

#[test]
fn progress_through_the_doorway_keeps_pico_going() {
    let mut m = EscapeMission::new(EscapeConfig::default());
    let open = scan(|_| 2.0);
    for k in 0..m.cfg.exit_sightings {
        m.step(
            &pose(0.0, 0.0, 0.0),
            &gap(2.0, -0.4, 2.0, 0.4),
            &open,
            k as f64 * 0.1,
        );
    }
    let ax = 2.0 - m.cfg.approach_m;
    m.step(&pose(ax, 0.0, 0.0), &nothing(), &open, 1.0);
    assert_eq!(m.chart.state(), State::Through);
    // 0.2 m farther every 5 s: slow, but never stuck.
    for k in 1..10 {
        m.step(
            &pose(ax + 0.2 * k as f64, 0.0, 0.0),
            &nothing(),
            &open,
            1.0 + 5.0 * k as f64,
        );
        assert_eq!(m.chart.state(), State::Through, "step {k}: {}", said(&m));
    }
}

#[test]
fn down_the_corridor_pico_goes_at_the_top_speed_with_room_and_slower_without() {
    let m = EscapeMission::new(EscapeConfig::default());
    // PICO on the axis of a corridor along x, facing along it.
    let corridor = |width: f32| scan(move |a: f32| (width / 2.0 / a.sin().abs()).min(10.0));
    let speed = |width| {
        m.through(
            &pose(0.0, 0.0, 0.0),
            &corridor(width),
            (0.0, 0.0),
            (1.0, 0.0),
        )
        .vx_mps
    };
    let top = m.cfg.through_speed_mps;
    assert_eq!(speed(1.2), top, "0.4 m of room each side");
    // 0.5 m wide: 4.5 cm each side of PICO's 0.41 m.
    let narrow = speed(0.5);
    assert!(narrow > 0.2 && narrow < 0.8 * top, "{narrow}");
    // 0.55 m: 7 cm each side.
    assert!(speed(0.55) > narrow && speed(0.55) < top);
}
