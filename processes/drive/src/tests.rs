//! Unit tests of drive, without shared memory.
use super::*;

#[test]
fn the_goal_is_turned_into_the_robot_frame() {
    // PICO at (1, 1) facing +y; a goal at (1, 3) lies 2 m straight ahead,
    // one at (0, 1) 1 m to its left.
    let pose = Pose::new(
        1.0,
        1.0,
        std::f64::consts::FRAC_PI_2,
        pico_ipc_types::LocaliserStatus::Tracking,
    );
    let (x, y) = goal_in_robot_frame(&pose, 1.0, 3.0);
    assert!((x - 2.0).abs() < 1e-12 && y.abs() < 1e-12);
    let (x, y) = goal_in_robot_frame(&pose, 0.0, 1.0);
    assert!(x.abs() < 1e-12 && (y - 1.0).abs() < 1e-12);
}

#[test]
fn absurd_targets_are_refused_and_counted() {
    let mut d = Drive::new(DriveConfig::default());
    let mut t = DriveTarget::with_mode(DriveMode::Velocity);
    t.vx_mps = 1e9;
    let (cmd, notes) = d.step(&t, None, &[], 0.0, 1.0 / 30.0);
    assert!(notes.refused);
    assert_eq!(d.refused, 1);
    assert_eq!((cmd.vx_mps, cmd.vy_mps, cmd.wz_radps), (0.0, 0.0, 0.0));
}

#[test]
fn limits_hold_whatever_is_asked() {
    let mut d = Drive::new(DriveConfig::default());
    let mut t = DriveTarget::with_mode(DriveMode::Velocity);
    t.vx_mps = 3.0;
    t.vy_mps = 3.0;
    t.wz_radps = 9.0;
    for k in 0..200 {
        let (c, _) = d.step(&t, None, &[], k as f64 / 30.0, 1.0 / 30.0);
        assert!(c.vx_mps.hypot(c.vy_mps) <= 0.5 + 1e-9 && c.wz_radps.abs() <= 1.2 + 1e-9);
    }
}

#[test]
fn a_wall_ahead_stops_forward_motion_but_not_sideways() {
    let mut d = Drive::new(DriveConfig::default());
    let wall: Vec<Beam> = (0..50)
        .map(|i| Beam {
            x_m: 0.2,
            y_m: -0.5 + i as f32 * 0.02,
            range_m: 0.3,
            index: i,
        })
        .collect();
    let mut t = DriveTarget::with_mode(DriveMode::Velocity);
    t.vx_mps = 0.3;
    t.avoid = 0;
    let (c, n) = d.step(&t, None, &wall, 0.0, 1.0 / 30.0);
    assert!(n.stopped && c.vx_mps == 0.0);
    let mut t = DriveTarget::with_mode(DriveMode::Velocity);
    t.vy_mps = 0.3;
    t.avoid = 0;
    let (c, n) = d.step(&t, None, &wall, 0.0, 1.0 / 30.0);
    assert!(!n.stopped && c.vy_mps > 0.0);
}

/// The laser's view of a 0.2 m person centred at (`cx`, `cy`): the arc
/// facing the laser, a beam every 4 mrad.
fn person(cx: f32, cy: f32) -> Vec<Beam> {
    let r = 0.2f32;
    let (d, at) = (cx.hypot(cy), cy.atan2(cx));
    let half = (r / d).asin();
    (0..)
        .map(|i| -half + i as f32 * 0.004)
        .take_while(|a| *a < half)
        .enumerate()
        .map(|(i, a)| {
            // The near intersection of the beam at bearing `at + a` with the circle.
            let range = d * a.cos() - (r * r - (d * a.sin()).powi(2)).max(0.0).sqrt();
            let (s, c) = (at + a).sin_cos();
            Beam {
                x_m: range * c,
                y_m: range * s,
                range_m: range,
                index: i as u32,
            }
        })
        .collect()
}

#[test]
fn a_slide_past_a_person_at_the_front_corner_never_drives_into_them() {
    // Asked to slide left slowly and to go ahead, with a person just
    // off the front right corner (seed 23 of hospital-random): the
    // commands sent, raised to static friction, must keep clear of them.
    let mut d = Drive::new(DriveConfig::default());
    let (mut cx, mut cy) = (0.404f32, -0.179f32);
    let dt = 1.0 / 30.0;
    let mut t = DriveTarget::with_mode(DriveMode::Velocity);
    t.vx_mps = 0.15;
    t.vy_mps = 0.055;
    t.avoid = 0;
    for tick in 0..90 {
        let (c, _) = d.step(&t, None, &person(cx, cy), tick as f64 * dt, dt);
        cx -= (c.vx_mps * dt) as f32;
        cy -= (c.vy_mps * dt) as f32;
        let true_gap = {
            let dx = (cx.abs() - field::HALF_DEPTH_M).max(0.0);
            let dy = (cy.abs() - field::HALF_WIDTH_M).max(0.0);
            dx.hypot(dy) - 0.2
        };
        assert!(
            true_gap > 0.002,
            "tick {tick}: {true_gap:.4} m from the person after ({:.3}, {:.3})",
            c.vx_mps,
            c.vy_mps
        );
    }
}

/// What the laser sees of `all` (robot frame): the points within ±2 rad,
/// and a wall far ahead at both edges of its view.
fn laser_view(all: Vec<Beam>) -> Vec<Beam> {
    let mut seen: Vec<Beam> = all
        .into_iter()
        .filter(|b| b.y_m.atan2(b.x_m).abs() <= 2.0)
        .collect();
    for a in [-2.0f32, 2.0] {
        seen.push(Beam {
            x_m: 3.0 * a.cos(),
            y_m: 3.0 * a.sin(),
            range_m: 3.0,
            index: 0,
        });
    }
    seen
}

#[test]
fn turning_never_sweeps_a_rear_corner_into_what_the_laser_saw_a_moment_ago() {
    // Hospital-random seed 91 (particles): PICO turns right in place
    // beside a door jamb. The laser covers ±2 rad; the jamb's corner,
    // 0.26 m from PICO's centre at its left, passes out of view as PICO
    // turns, then the footprint's rear left corner (0.27 m out) swings
    // into it. Drive must remember it.
    let r = 0.262f32;
    let post: Vec<(f32, f32)> = (-3..=3)
        .map(|k| {
            let a = 1.9 + k as f32 * 0.01;
            (r * a.cos(), r * a.sin())
        })
        .collect();
    let mut yaw = 0.0f32;
    let mut d = Drive::new(DriveConfig::default());
    let mut t = DriveTarget::with_mode(DriveMode::Velocity);
    t.wz_radps = -0.3;
    t.avoid = 0;
    let dt = 1.0f32 / 30.0;
    let mut out_of_view = false;
    for tick in 0..120 {
        let (s, c) = yaw.sin_cos();
        let all: Vec<Beam> = post
            .iter()
            .enumerate()
            .map(|(i, &(px, py))| {
                let (lx, ly) = (c * px + s * py, -s * px + c * py);
                Beam {
                    x_m: lx,
                    y_m: ly,
                    range_m: lx.hypot(ly),
                    index: i as u32,
                }
            })
            .collect();
        let gap = all
            .iter()
            .map(|b| field::footprint_distance(b.x_m, b.y_m))
            .fold(f32::INFINITY, f32::min);
        assert!(gap > 0.0, "tick {tick}: the footprint touches the post");
        let seen = laser_view(all);
        out_of_view |= seen.len() == 2;
        let pose = Pose::new(
            0.0,
            0.0,
            f64::from(yaw),
            pico_ipc_types::LocaliserStatus::Tracking,
        );
        let (cmd, _) = d.step(
            &t,
            Some(&pose),
            &seen,
            f64::from(tick as f32 * dt),
            f64::from(dt),
        );
        yaw += cmd.wz_radps as f32 * dt;
    }
    assert!(out_of_view, "the post never left the laser's view");
}

/// Drives `route` (map frame, the last point the end) with drive's own
/// commands integrated as the base would, from `start`; returns the speed
/// of every tick and where PICO ended.
fn drive_route(start: Pose2, route: &[(f64, f64)]) -> (Vec<f64>, Pose2) {
    let mut d = Drive::new(DriveConfig::default());
    let (path, end) = route.split_at(route.len() - 1);
    let t = DriveTarget::follow(path, end[0], 0.5);
    let mut at = start;
    let dt = 1.0 / 30.0;
    let mut speeds = Vec::new();
    for tick in 0..3000 {
        let pose = Pose::new(
            at.p.x,
            at.p.y,
            at.yaw,
            pico_ipc_types::LocaliserStatus::Tracking,
        );
        let (cmd, notes) = d.step(&t, Some(&pose), &[], f64::from(tick) * dt, dt);
        if notes.arrived && cmd.vx_mps.hypot(cmd.vy_mps) < 1e-6 {
            break;
        }
        let step = Pose2::new(cmd.vx_mps * dt, cmd.vy_mps * dt, cmd.wz_radps * dt);
        at = at * step;
        speeds.push(cmd.vx_mps.hypot(cmd.vy_mps));
    }
    (speeds, at)
}

#[test]
fn a_route_of_five_points_is_driven_as_one_motion_without_stopping_at_them() {
    // Five points with turns of 45-90 degrees, 1-2 m apart; PICO starts at
    // the first facing away from the second (it turns as it goes).
    let route = [
        (0.0, 0.0),
        (1.5, 0.0),
        (2.5, 1.0),
        (2.5, 2.5),
        (1.0, 3.0),
        (0.0, 3.5),
    ];
    let (speeds, end) = drive_route(Pose2::new(0.0, 0.0, 2.0), &route[1..]);
    assert!(
        end.p.metric_distance(&Vec2::new(0.0, 3.5)) < 0.06,
        "ended at {end:?}"
    );
    // Once under way (above 0.3 m/s), never below 0.15 m/s until the last
    // stretch to the end: no stop at any point of the route.
    let going = speeds.iter().position(|&v| v > 0.3).expect("under way");
    let last = speeds.len() - 1 - speeds.iter().rev().position(|&v| v > 0.3).expect("fast");
    let slowest = speeds[going..=last]
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    assert!(
        slowest > 0.15,
        "slowed to {slowest} m/s between the first and the last point"
    );
    // And quicker than stopping and turning at every point would be: the
    // route is 6.9 m long; at 0.5 m/s that is 13.8 s.
    let took = speeds.len() as f64 / 30.0;
    assert!(took < 19.0, "took {took} s");
}

/// The forward speeds drive commands over `secs` s of scans every `dt` s,
/// asked for 0.5 m/s in open space.
fn speeds_at(dt: f64, secs: f64) -> Vec<f64> {
    let mut d = Drive::new(DriveConfig::default());
    let mut t = DriveTarget::with_mode(DriveMode::Velocity);
    t.vx_mps = 0.5;
    t.avoid = 0;
    (0..(secs / dt).round() as usize)
        .map(|k| d.step(&t, None, &[], k as f64 * dt, dt).0.vx_mps)
        .collect()
}

#[test]
fn the_acceleration_limit_holds_at_any_laser_rate() {
    let cfg = DriveConfig::default();
    let mut reached = Vec::new();
    for dt in [1.0 / 1000.0, 1.0 / 40.0, 1.0 / 30.0] {
        let v = speeds_at(dt, 2.0);
        for w in v.windows(2) {
            // Off a standstill the speed is lifted to the static-friction
            // minimum at once: the limit holds from there on.
            if w[0] >= cfg.min_speed_x_mps {
                let a = (w[1] - w[0]) / dt;
                assert!(a <= cfg.max_accel_mps2 + 1e-6, "{a} m/s² at {dt} s steps");
            }
        }
        reached.push(v.iter().position(|&s| s >= 0.45).unwrap() as f64 * dt);
    }
    // The same motion in time, whatever the rate.
    assert!((reached[0] - reached[2]).abs() < 0.1, "{reached:?}");
}

#[test]
fn a_blind_scan_stops_pico_and_it_starts_again_from_rest() {
    assert!(!Drive::can_see(&[]));
    let few: Vec<Beam> = (0..MIN_SEEN_POINTS as u32 - 1)
        .map(|i| Beam {
            x_m: 2.0,
            y_m: i as f32 * 0.01,
            range_m: 2.0,
            index: i,
        })
        .collect();
    assert!(!Drive::can_see(&few));
    let mut d = Drive::new(DriveConfig::default());
    let mut t = DriveTarget::with_mode(DriveMode::Velocity);
    t.vx_mps = 0.5;
    t.avoid = 0;
    let dt = 1.0 / 30.0;
    for k in 0..60 {
        d.step(&t, None, &[], k as f64 * dt, dt);
    }
    let c = d.stop_now();
    assert_eq!((c.vx_mps, c.vy_mps, c.wz_radps), (0.0, 0.0, 0.0));
    let (c, _) = d.step(&t, None, &[], 2.0, dt);
    assert!(
        c.vx_mps < 0.1,
        "after a blind stop drive starts from rest: {}",
        c.vx_mps
    );
}

#[test]
fn a_recovery_slide_on_both_axes_is_sent_from_its_first_tick_as_judged() {
    // A slide 22.5 degrees off the heading, raised past the sideways
    // friction along its direction, in a room with nothing near.
    let cfg = DriveConfig::default();
    let lim = recovery::RecoveryLimits {
        turn_radps: cfg.recovery_turn_radps,
        slide_mps: cfg.recovery_mps,
        clearance_m: cfg.recovery_clearance_m,
        view_rad: cfg.view_rad,
        min_speed_mps: (cfg.min_speed_x_mps, cfg.min_speed_y_mps),
    };
    let a = std::f64::consts::PI / 8.0;
    let (sx, sy) =
        recovery::executable(&lim, cfg.recovery_mps * a.cos(), cfg.recovery_mps * a.sin());
    assert!(sy >= cfg.min_speed_y_mps - 1e-12 && sx > sy, "{sx} {sy}");
    let far: Vec<Beam> = (0..40)
        .map(|i| Beam {
            x_m: 2.0,
            y_m: -1.0 + i as f32 * 0.05,
            range_m: 2.0,
            index: i,
        })
        .collect();
    let mut d = Drive::new(cfg);
    d.recovery = Some((10.0, recovery::Motion::Slide(sx, sy)));
    let halt = DriveTarget::with_mode(DriveMode::Halt);
    // Ramped axis by axis it would start with nothing, then go at 57
    // degrees (both axes at their friction) instead of 22.5.
    for k in 0..10 {
        let (c, notes) = d.step(&halt, None, &far, k as f64 / 30.0, 1.0 / 30.0);
        assert!(notes.recovering);
        assert_eq!((c.vx_mps, c.vy_mps, c.wz_radps), (sx, sy, 0.0), "tick {k}");
    }
}

#[test]
fn pico_does_not_back_into_a_person_who_walked_out_of_view_behind_it() {
    // Hallway seed 89: someone walks towards PICO's back-left, out of the
    // laser's ±2 rad while still 0.6 m from the footprint (too far for what
    // drive remembers of its surroundings), and stops 0.1 m from it (as
    // people do); then PICO is asked to move back-left. The stops must know they are
    // there, though the laser does not show them.
    let mut d = Drive::new(DriveConfig::default());
    let dt = 1.0 / 30.0;
    let (mut px, mut py) = (0.0f64, 0.0f64);
    let (wx, mut wy) = (-0.45f64, 1.6f64);
    let gap = |px: f64, py: f64, wy: f64| {
        let (x, y) = ((wx - px) as f32, (wy - py) as f32);
        field::footprint_distance(x, y) - 0.2
    };
    let mut was_out_of_view = false;
    for tick in 0..200 {
        let t_s = tick as f64 * dt;
        // The walker: on at 0.35 m/s unless that brings them within 0.1 m.
        let next = wy - 0.35 * dt;
        if gap(px, py, next) >= 0.1 {
            wy = next;
        }
        let (lx, ly) = ((wx - px) as f32, (wy - py) as f32);
        let in_view = ly.atan2(lx).abs() <= 2.0;
        was_out_of_view |= !in_view;
        let seen = laser_view(person(lx, ly));
        let tracks = [tracked_person(lx, ly, 0.0, -0.35)];
        d.see_tracks(if in_view { &tracks[..] } else { &[] });
        let mut target = DriveTarget::with_mode(DriveMode::Velocity);
        target.avoid = 0;
        if t_s > 4.0 {
            (target.vx_mps, target.vy_mps) = (-0.15, 0.1);
        }
        let pose = Pose::new(px, py, 0.0, pico_ipc_types::LocaliserStatus::Tracking);
        let (c, _) = d.step(&target, Some(&pose), &seen, t_s, dt);
        px += c.vx_mps * dt;
        py += c.vy_mps * dt;
        assert!(
            gap(px, py, wy) > 0.0,
            "tick {tick}: PICO at ({px:.3}, {py:.3}) touches the person at ({wx}, {wy:.3})"
        );
    }
    assert!(was_out_of_view, "the person never left the laser's view");
}

/// A laser point at (`x`, `y`) (robot frame): for the tests of every module.
pub(crate) fn beam(x: f32, y: f32) -> Beam {
    Beam {
        x_m: x,
        y_m: y,
        range_m: x.hypot(y),
        index: 0,
    }
}

/// A person the tracker follows at (`x`, `y`) going at (`vx`, `vy`) (robot
/// frame), 0.2 m in radius, seen moving: for the tests of every module.
pub(crate) fn tracked_person(x: f32, y: f32, vx: f32, vy: f32) -> Track {
    Track {
        x_m: x,
        y_m: y,
        vx_mps: vx,
        vy_mps: vy,
        radius_m: 0.2,
        age: 30,
        moving: 1,
        id: 1,
    }
}
