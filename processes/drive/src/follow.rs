//! Route following for a holonomic base: PICO drives a route's next points
//! as one motion, the way a pure-pursuit controller does, but without the
//! differential robot's constraints. Each tick:
//!
//! - the route from PICO's centre through the points to the end is a
//!   polyline in the robot frame; PICO aims at the **carrot**, the point
//!   `lookahead` metres along it, so that it blends through a point instead
//!   of stopping at it. The carrot is pulled back towards the corner while
//!   the straight way to it would bring the footprint nearer to anything the
//!   laser sees than the clearance (a corner is cut only as far as the
//!   laser shows room), and never behind the next point of the route;
//! - it **translates** straight towards the carrot, sideways or diagonally
//!   as needed, and **turns while it translates** so that the laser looks
//!   where it goes (or, over the last stretch, to the heading asked for at
//!   the end);
//! - its **speed** is the least of the cap, the speed from which it can stop
//!   at the end, the speed from which it can slow to each coming corner's
//!   speed (lower the sharper the corner), the speed from which it can stop
//!   short of what it sees in the way, a share of the top speed that grows
//!   with the room beside the footprint, and a slow speed when the motion
//!   points outside the laser's view;
//! - and, of those speeds, the fastest whose straight motion over the next
//!   [`HORIZON_S`](crate::movers::HORIZON_S) keeps clear of where every **moving** thing the tracker
//!   follows will be (a velocity obstacle along the route's direction):
//!   behind a person going the same way PICO goes at their pace, before one
//!   coming towards it or crossing it stops and lets them pass.
//!
//! What it returns is a request: drive's S-curves, potential field and
//! footprint stop apply to it as to every other.

use crate::field::{self, HALF_DEPTH_M, HALF_WIDTH_M};
use crate::movers::{clear_of_movers, step_aside};
use crate::scurve::SCurve;
use pico_ipc_types::{Beam, Track};
use pico_world::{Pose2, Vec2, wrap_angle};

/// What route following needs of drive's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowLimits {
    /// How far along the route PICO aims, m.
    pub lookahead_m: f64,
    /// The room the straight way to the carrot keeps from what is seen, m.
    pub clearance_m: f32,
    /// Below this room beside the footprint PICO slows, m.
    pub slow_within_m: f32,
    /// The share of the top speed kept with no room beside the footprint.
    pub slow_share: f64,
    /// Top speed for a motion outside the laser's view, m/s.
    pub blind_mps: f64,
    /// A motion farther off the heading than this is outside the laser's
    /// view, rad.
    pub view_rad: f64,
    /// Speed through a corner that turns back on itself, m/s (a straight
    /// one is taken at the top speed; in between, by the turn's cosine).
    pub hairpin_mps: f64,
    /// The end point is reached within this, m.
    pub goal_tolerance_m: f64,
    /// Within this of the end, PICO turns to the heading asked for there, m.
    pub face_within_m: f64,
}

/// What one tick of route following asks for (robot frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Request {
    /// Forward velocity, m/s.
    pub vx: f64,
    /// Leftward velocity, m/s.
    pub vy: f64,
    /// Rotation rate, rad/s.
    pub wz: f64,
    /// The end point is reached.
    pub arrived: bool,
}

/// The route's remaining polyline in the robot frame, from PICO's centre.
struct Polyline {
    nodes: Vec<Vec2>,
}

impl Polyline {
    fn new(pose: &Pose2, points: &[Vec2]) -> Self {
        let mut nodes = Vec::with_capacity(points.len() + 1);
        nodes.push(Vec2::zeros());
        nodes.extend(points.iter().map(|&p| pose.to_local(p)));
        Self { nodes }
    }

    fn length(&self) -> f64 {
        self.nodes.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
    }

    /// The point `s` metres along (the end beyond the length).
    fn at(&self, s: f64) -> Vec2 {
        let mut left = s.max(0.0);
        for w in self.nodes.windows(2) {
            let len = (w[1] - w[0]).norm();
            if left <= len && len > 0.0 {
                return w[0] + (w[1] - w[0]) * (left / len);
            }
            left -= len;
        }
        self.nodes.last().copied().unwrap_or_else(Vec2::zeros)
    }

    /// Every corner ahead: (distance along, turn angle in [0, π]).
    fn corners(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        let mut along = 0.0;
        self.nodes.windows(3).filter_map(move |w| {
            let (a, b) = (w[1] - w[0], w[2] - w[1]);
            along += a.norm();
            let (la, lb) = (a.norm(), b.norm());
            (la > 1e-6 && lb > 1e-6)
                .then(|| (along, (a.dot(&b) / (la * lb)).clamp(-1.0, 1.0).acos()))
        })
    }
}

/// One tick of route following: PICO at `pose` (map frame) drives through
/// `points` (map frame; the last is the end, where it stops), seeing `beams`
/// (robot frame), at up to `cap` m/s; `end_yaw` is the heading asked for at
/// the end. The translation and rotation axes (`vx`, `wz`) give the
/// approach speeds and their limits.
pub fn follow(
    lim: &FollowLimits,
    pose: &Pose2,
    points: &[Vec2],
    end_yaw: Option<f64>,
    (beams, movers): (&[Beam], &[Track]),
    cap: f64,
    (vx, wz): (&SCurve, &SCurve),
) -> Request {
    let line = Polyline::new(pose, ahead(pose.p, points, lim.lookahead_m / 2.0));
    let remaining = line.length();
    let end = line.nodes.last().copied().unwrap_or_else(Vec2::zeros);
    let heading_to = |yaw: f64| {
        wz.approach_speed(wrap_angle(yaw))
            .clamp(-wz.v_max, wz.v_max)
    };
    if end.norm() < lim.goal_tolerance_m {
        let turn = end_yaw.map_or(0.0, |y| heading_to(wrap_angle(y - pose.yaw)));
        return Request {
            vx: 0.0,
            vy: 0.0,
            wz: turn,
            arrived: true,
        };
    }
    let carrot = carrot(lim, &line, remaining, beams);
    let dist = carrot.norm().max(1e-9);
    let (ux, uy) = (carrot.x / dist, carrot.y / dist);
    let speed = speed(lim, &line, remaining, (ux, uy), beams, cap, vx);
    let speed = clear_of_movers(speed, (ux, uy), movers);
    // Held up by someone coming towards it whom standing still would not
    // let by (a passage, PICO on their line): PICO steps aside.
    let (mx, my) = if speed > 0.0 {
        (speed * ux, speed * uy)
    } else {
        step_aside((ux, uy), beams, movers, lim.view_rad).unwrap_or((0.0, 0.0))
    };
    // Face where PICO goes; over the last stretch, the heading asked for
    // (unless the way there is outside the laser's view and more than a
    // short correction: then PICO turns to look where it goes).
    let motion = uy.atan2(ux);
    let blind = motion.abs() > lim.view_rad && remaining > BLIND_REACH_M;
    let turn = match end_yaw {
        // Over the last stretch PICO turns to the end's heading as far as
        // the laser keeps looking where it goes (the rest at the end).
        Some(y) if remaining < lim.face_within_m && !blind => {
            let want = wrap_angle(y - pose.yaw);
            let r = if remaining <= BLIND_REACH_M {
                want
            } else {
                in_view(want, motion, lim.view_rad)
            };
            wz.approach_speed(r).clamp(-wz.v_max, wz.v_max)
        }
        _ if remaining < 2.0 * lim.goal_tolerance_m + 0.1 => 0.0,
        _ => heading_to(uy.atan2(ux)),
    };
    Request {
        vx: mx,
        vy: my,
        wz: turn,
        arrived: false,
    }
}

/// Of a rotation `want` (rad), the part that keeps a motion at bearing
/// `motion` (robot frame) within `view` of the heading: `want` itself (or
/// the same heading the long way round) when it does, else as far towards
/// it as the view allows.
fn in_view(want: f64, motion: f64, view: f64) -> f64 {
    let (lo, hi) = (motion - view, motion + view);
    [
        want,
        want - std::f64::consts::TAU,
        want + std::f64::consts::TAU,
    ]
    .into_iter()
    .map(|r| (r.clamp(lo, hi), (r.clamp(lo, hi) - r).abs()))
    .min_by(|a, b| a.1.total_cmp(&b.1))
    .map_or(0.0, |(r, _)| r)
}

/// The points still ahead of PICO at `here`: the leading ones it has
/// passed (within `radius` of one, or beyond it on the way to the next and
/// within `radius` of that way) are left out, so that PICO does not turn
/// back for a point the mission has not yet seen it pass. The end stays.
fn ahead(here: Vec2, points: &[Vec2], radius: f64) -> &[Vec2] {
    let passed = |k: usize| pico_world::passed(here, points[k], Some(points[k + 1]), radius);
    // The last point passed: everything up to it is behind PICO.
    let from = (0..points.len().saturating_sub(1))
        .rev()
        .find(|&k| passed(k))
        .map_or(0, |k| k + 1);
    &points[from..]
}

/// The point PICO aims at: `lookahead` along the route, pulled back towards
/// the next point until the straight way to it is clear.
fn carrot(lim: &FollowLimits, line: &Polyline, remaining: f64, beams: &[Beam]) -> Vec2 {
    let first = line.nodes.get(1).map_or(0.0, |p| p.norm());
    let mut s = lim.lookahead_m.min(remaining);
    // On the way to the next point the carrot is on the route's own leg.
    if s <= first {
        return line.at(s);
    }
    let near: Vec<&Beam> = field::within(beams, lim.lookahead_m as f32 + lim.clearance_m).collect();
    while s > first {
        let c = line.at(s);
        if way_is_clear(&near, c, lim.clearance_m) {
            return c;
        }
        s -= 0.1;
    }
    line.at(first)
}

/// Whether the footprint driven straight from the centre to `to` keeps
/// `clearance` from every point, or at least does not come nearer to any
/// point within it than it is now.
fn way_is_clear(near: &[&Beam], to: Vec2, clearance: f32) -> bool {
    const STEPS: usize = 6;
    let (tx, ty) = (to.x as f32, to.y as f32);
    near.iter().all(|b| {
        let now = field::footprint_distance(b.x_m, b.y_m);
        let swept = (1..=STEPS)
            .map(|k| {
                let f = k as f32 / STEPS as f32;
                field::footprint_distance(b.x_m - tx * f, b.y_m - ty * f)
            })
            .fold(f32::INFINITY, f32::min);
        swept >= clearance || swept >= now - 1e-3
    })
}

/// How fast PICO may go along (ux, uy) this tick.
fn speed(
    lim: &FollowLimits,
    line: &Polyline,
    remaining: f64,
    (ux, uy): (f64, f64),
    beams: &[Beam],
    cap: f64,
    vx: &SCurve,
) -> f64 {
    let top = cap.min(vx.v_max);
    // Stopping at the end, and slowing in time for every corner.
    let mut v = vx.approach_speed(remaining).abs().min(top);
    for (along, turn) in line.corners() {
        let at_corner =
            (lim.hairpin_mps + (top - lim.hairpin_mps) * (1.0 + turn.cos()) / 2.0).max(0.0);
        v = v.min((at_corner * at_corner + vx.a_max * along).sqrt());
    }
    // Slowing to a creep short of what is in the way (the footprint stop
    // then stops or slides PICO along it, axis by axis).
    let free = free_along(beams, ux as f32, uy as f32);
    if free.is_finite() {
        let short = vx.approach_speed(f64::from(free - 0.03).max(0.0)).abs();
        v = v.min(short.max(CREEP_MPS));
    }
    // Slower with little room beside the footprint.
    let room = field::within(beams, lim.slow_within_m)
        .map(|b| field::footprint_distance(b.x_m, b.y_m))
        .fold(f32::INFINITY, f32::min)
        .min(lim.slow_within_m);
    let share =
        lim.slow_share + (1.0 - lim.slow_share) * f64::from(room / lim.slow_within_m.max(1e-6));
    v = v.min(top * share.clamp(0.0, 1.0));
    if uy.atan2(ux).abs() > lim.view_rad {
        // Only a short correction (an overshoot: the footprint has just
        // been there) is driven where the laser does not look.
        v = v.min(if remaining <= BLIND_REACH_M {
            lim.blind_mps
        } else {
            0.0
        });
    }
    v
}

/// The speed PICO creeps at towards something in its way, m/s.
const CREEP_MPS: f64 = 0.06;

/// How far from the end a motion outside the laser's view may still be
/// driven (slowly), m.
pub const BLIND_REACH_M: f64 = 0.3;

/// How far the footprint can move along the unit (ux, uy) before it touches
/// a point (∞ when nothing is in the way): a point counts when it lies within
/// the footprint's half extent across the motion, and its distance is how
/// far ahead of the footprint's leading extent it lies.
pub fn free_along(beams: &[Beam], ux: f32, uy: f32) -> f32 {
    let across_half = (HALF_DEPTH_M * uy).abs() + (HALF_WIDTH_M * ux).abs();
    let ahead_half = (HALF_DEPTH_M * ux).abs() + (HALF_WIDTH_M * uy).abs();
    beams
        .iter()
        .filter_map(|b| {
            let along = b.x_m * ux + b.y_m * uy;
            let across = (b.y_m * ux - b.x_m * uy).abs();
            (along > 0.0 && across < across_half).then_some((along - ahead_half).max(0.0))
        })
        .fold(f32::INFINITY, f32::min)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lim() -> FollowLimits {
        crate::DriveConfig::default().follow_limits()
    }

    fn axes() -> (SCurve, SCurve) {
        (SCurve::new(0.5, 0.8, 4.0), SCurve::new(1.2, 2.5, 12.0))
    }

    #[test]
    fn free_along_sees_what_is_in_the_footprints_way_only() {
        let wall = |x: f32| Beam {
            x_m: x,
            y_m: 0.0,
            range_m: x,
            index: 0,
        };
        assert!((free_along(&[wall(1.0)], 1.0, 0.0) - (1.0 - HALF_DEPTH_M)).abs() < 1e-6);
        // Beside the way, or behind: nothing in the way.
        let beside = Beam {
            x_m: 1.0,
            y_m: 0.3,
            range_m: 1.0,
            index: 0,
        };
        assert!(free_along(&[beside], 1.0, 0.0).is_infinite());
        assert!(free_along(&[wall(1.0)], -1.0, 0.0).is_infinite());
        // Sideways, the footprint's half width leads.
        let left = Beam {
            x_m: 0.0,
            y_m: 0.8,
            range_m: 0.8,
            index: 0,
        };
        assert!((free_along(&[left], 0.0, 1.0) - (0.8 - HALF_WIDTH_M)).abs() < 1e-6);
    }

    #[test]
    fn a_point_on_the_way_is_driven_through_at_speed_and_the_end_is_stopped_at() {
        let (vx, wz) = axes();
        let pose = Pose2::new(0.0, 0.0, 0.0);
        // A straight route: 1 m to a point, 1 m on to the end.
        let pts = [Vec2::new(1.0, 0.0), Vec2::new(2.0, 0.0)];
        let r = follow(
            &lim(),
            &Pose2::new(0.9, 0.0, 0.0),
            &pts,
            None,
            (&[], &[]),
            0.5,
            (&vx, &wz),
        );
        assert!(r.vx > 0.45, "through the point at speed: {r:?}");
        let r = follow(&lim(), &pose, &pts[1..], None, (&[], &[]), 0.5, (&vx, &wz));
        assert!(r.vx > 0.45, "{r:?}");
        let r = follow(
            &lim(),
            &Pose2::new(1.99, 0.0, 0.0),
            &pts,
            None,
            (&[], &[]),
            0.5,
            (&vx, &wz),
        );
        assert!(r.arrived && r.vx == 0.0);
    }

    #[test]
    fn a_corner_is_blended_and_taken_slower_the_sharper_it_is() {
        let (vx, wz) = axes();
        let at = Pose2::new(0.8, 0.0, 0.0);
        let right_angle = [Vec2::new(1.0, 0.0), Vec2::new(1.0, 2.0)];
        let r = follow(&lim(), &at, &right_angle, None, (&[], &[]), 0.5, (&vx, &wz));
        assert!(r.vy > 0.05, "the carrot is past the corner: {r:?}");
        let hairpin = [Vec2::new(1.0, 0.0), Vec2::new(-1.0, 0.05)];
        let s = follow(
            &lim(),
            &Pose2::new(0.9, 0.0, 0.0),
            &hairpin,
            None,
            (&[], &[]),
            0.5,
            (&vx, &wz),
        );
        let straight = [Vec2::new(1.0, 0.0), Vec2::new(3.0, 0.0)];
        let t = follow(
            &lim(),
            &Pose2::new(0.9, 0.0, 0.0),
            &straight,
            None,
            (&[], &[]),
            0.5,
            (&vx, &wz),
        );
        assert!(s.vx.hypot(s.vy) < t.vx.hypot(t.vy) - 0.1, "{s:?} {t:?}");
    }

    #[test]
    fn a_corner_is_cut_only_as_far_as_the_laser_shows_room() {
        let (vx, wz) = axes();
        // Round a wall corner: the route goes to (1, 0) then up to (1, 2);
        // the wall's corner is at (0.7, 0.3), inside the bend.
        let pts = [Vec2::new(1.0, 0.0), Vec2::new(1.0, 2.0)];
        let wall: Vec<Beam> = (0..20)
            .map(|i| {
                let x = 0.7 - i as f32 * 0.03;
                Beam {
                    x_m: x,
                    y_m: 0.3,
                    range_m: x.hypot(0.3),
                    index: i,
                }
            })
            .collect();
        let open = follow(
            &lim(),
            &Pose2::new(0.6, 0.0, 0.0),
            &pts,
            None,
            (&[], &[]),
            0.5,
            (&vx, &wz),
        );
        let walled = follow(
            &lim(),
            &Pose2::new(0.6, 0.0, 0.0),
            &pts,
            None,
            (&wall, &[]),
            0.5,
            (&vx, &wz),
        );
        let bearing = |r: &Request| r.vy.atan2(r.vx);
        assert!(
            bearing(&walled) < bearing(&open) - 0.1,
            "{walled:?} {open:?}"
        );
    }

    #[test]
    fn it_translates_sideways_while_it_turns_but_not_where_the_laser_is_blind() {
        let (vx, wz) = axes();
        let at = Pose2::new(0.0, 0.0, 0.0);
        // A point to the left: PICO slides left at once and turns to it.
        let left = [Vec2::new(0.0, 2.0)];
        let r = follow(&lim(), &at, &left, None, (&[], &[]), 0.5, (&vx, &wz));
        assert!(r.vy > 0.3 && r.vx.abs() < 1e-6 && r.wz > 0.5, "{r:?}");
        // A point straight behind lies outside the laser's ±2 rad: PICO
        // turns towards it without translating blind, even when asked to
        // face the other way there.
        let behind = [Vec2::new(-2.0, 0.01)];
        let r = follow(&lim(), &at, &behind, None, (&[], &[]), 0.5, (&vx, &wz));
        assert!(r.vx.hypot(r.vy) < 1e-9 && r.wz.abs() > 0.5, "{r:?}");
        let r = follow(
            &lim(),
            &at,
            &[Vec2::new(-0.5, 0.01)],
            Some(0.0),
            (&[], &[]),
            0.5,
            (&vx, &wz),
        );
        assert!(r.vx.hypot(r.vy) < 1e-9 && r.wz.abs() > 0.5, "{r:?}");
        // An overshoot of a few centimetres is corrected slowly, backwards.
        let r = follow(
            &lim(),
            &at,
            &[Vec2::new(-0.2, 0.0)],
            Some(0.0),
            (&[], &[]),
            0.5,
            (&vx, &wz),
        );
        assert!(r.vx < 0.0 && r.vx.abs() <= lim().blind_mps + 1e-9, "{r:?}");
    }

    #[test]
    fn the_heading_asked_for_at_the_end_is_turned_to_on_the_last_stretch() {
        let (vx, wz) = axes();
        let r = follow(
            &lim(),
            &Pose2::new(0.0, 0.0, 0.0),
            &[Vec2::new(0.3, 0.0)],
            Some(1.5),
            (&[], &[]),
            0.5,
            (&vx, &wz),
        );
        assert!(r.wz > 0.3 && r.vx > 0.0, "{r:?}");
    }

    #[test]
    fn pico_on_the_way_of_someone_coming_towards_it_steps_aside_and_stands_when_it_may() {
        let person = |x, y, vx| crate::tests::tracked_person(x, y, vx, 0.0);
        // Coming straight at PICO along its way: standing would not do.
        let coming = [person(1.2, 0.05, -0.3)];
        let (x, y) = step_aside((1.0, 0.0), &[], &coming, 1.75).expect("a way aside");
        assert!(
            y.abs() > 0.1 && x.abs() < y.abs(),
            "across its way: {x} {y}"
        );
        // Away from the side they are on (a little to the left): right.
        assert!(y < 0.0, "{y}");
        // A wall close on the right: to the left instead.
        let wall: Vec<Beam> = (0..20)
            .map(|i| {
                let x = -0.5 + 0.05 * i as f32;
                Beam {
                    x_m: x,
                    y_m: -0.25,
                    range_m: x.hypot(0.25),
                    index: i,
                }
            })
            .collect();
        let (_, y) = step_aside((1.0, 0.0), &wall, &coming, 1.75).expect("a way aside");
        assert!(y > 0.0, "{y}");
        // Walking past beside PICO's way, or away: standing is safe.
        assert_eq!(
            step_aside((1.0, 0.0), &[], &[person(1.2, 0.9, -0.3)], 1.75),
            None
        );
        assert_eq!(
            step_aside((1.0, 0.0), &[], &[person(1.2, 0.0, 0.3)], 1.75),
            None
        );
        // And the request: someone coming at PICO in its way makes it move
        // across its way, not on.
        let (vx, wz) = axes();
        let r = follow(
            &lim(),
            &Pose2::new(0.0, 0.0, 0.0),
            &[Vec2::new(3.0, 0.0)],
            None,
            (&[], &coming),
            0.5,
            (&vx, &wz),
        );
        assert!(r.vx.abs() < 0.05 && r.vy.abs() > 0.1, "{r:?}");
    }
}
