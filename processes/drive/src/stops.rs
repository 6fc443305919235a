//! The footprint stops: whether a motion would bring PICO's footprint
//! closer than the stop margin to anything seen (a translation swept along
//! its way, a turn, or both at once), which drive checks on the command it
//! sends and on every recovery motion it chooses.
//!
//! A motion is stopped when it would bring the footprint within the margin
//! of anything and nearer than the nearest thing is now: sliding along a
//! wall PICO is already near is free. Inside the footprint the distance is
//! negative, the depth to its nearest side: a scan of a box alongside has
//! points a millimetre inside the footprint, and with the distance zero
//! there, nothing could come nearer than they were, every motion passed,
//! and a turn swung the front corner into the box (hallway seed 56). A
//! motion driving the footprint deeper into something is stopped.

use crate::field::{self, HALF_DEPTH_M, HALF_WIDTH_M};
use pico_ipc_types::Beam;

/// Whether turning at `wz` for the next 0.3 s (at least 0.05 rad) would
/// bring the footprint closer than `margin` to anything seen, and closer
/// than it is now.
pub(crate) fn turn_blocked(margin: f32, beams: &[Beam], wz: f64) -> bool {
    // The turn in place is the combined motion with no translation.
    let angle = (wz.abs() * 0.3).max(0.05).copysign(wz);
    turns_into(margin, beams, (0.0, 0.0, angle / 0.3))
}

/// Whether translating at (vx, vy) while turning at wz for the next 0.3 s
/// would bring the footprint closer than `margin` to anything seen, and
/// closer than it is now.
pub(crate) fn turns_into(margin: f32, beams: &[Beam], motion: (f64, f64, f64)) -> bool {
    let reach = margin + (motion.0.hypot(motion.1) * 0.3) as f32;
    let near: Vec<&Beam> = field::within(beams, reach).collect();
    let now = near
        .iter()
        .map(|b| signed_distance(b.x_m, b.y_m))
        .fold(f32::INFINITY, f32::min);
    let moved = near
        .iter()
        .map(|b| distance_moved(b, motion))
        .fold(f32::INFINITY, f32::min);
    moved < margin && moved < now - 1e-3
}

/// The nearest the footprint comes to the point `b` while translating at
/// (vx, vy) and turning at wz for the next 0.3 s (sampled at ¼, ½, ¾ and
/// 1), signed as [`signed_distance`].
fn distance_moved(b: &Beam, (vx, vy, wz): (f64, f64, f64)) -> f32 {
    (1..=4)
        .map(|k| {
            let t = 0.3 * f64::from(k) / 4.0;
            let (s, c) = ((wz * t) as f32).sin_cos();
            let (dx, dy) = ((vx * t) as f32, (vy * t) as f32);
            // A point seen from the footprint moved by (dx, dy) and turned
            // by `a` is the point less the move, turned by `-a`.
            let (x, y) = (b.x_m - dx, b.y_m - dy);
            signed_distance(c * x + s * y, -s * x + c * y)
        })
        .fold(f32::INFINITY, f32::min)
}

/// Distance from the footprint to a point (robot frame): as
/// [`field::footprint_distance`] outside, and inside less than zero, the
/// depth to the nearest side.
fn signed_distance(x: f32, y: f32) -> f32 {
    let d = field::footprint_distance(x, y);
    if d > 0.0 {
        d
    } else {
        -(HALF_DEPTH_M - x.abs()).min(HALF_WIDTH_M - y.abs())
    }
}

/// How far inside the laser's widest bearing a motion must point for PICO
/// to see where it goes, rad.
const UNSEEN_MARGIN_RAD: f32 = 0.05;

/// Whether the translation (vx, vy) points where the laser does not look:
/// beyond `widest`, the scan's widest bearing (less [`UNSEEN_MARGIN_RAD`]),
/// and beyond `view_rad`, which the laser always covers (a scan of an open
/// hall may have no return at its edges).
pub(crate) fn unseen_way(widest: f32, view_rad: f64, vx: f64, vy: f64) -> bool {
    if vx.hypot(vy) <= 1e-6 {
        return false;
    }
    let widest = widest - UNSEEN_MARGIN_RAD;
    (vy.atan2(vx) as f32).abs() > widest.max(view_rad as f32)
}

/// Whether moving at (vx, vy) would bring the footprint closer than
/// `margin` to anything seen.
pub(crate) fn blocks(margin: f32, beams: &[Beam], vx: f64, vy: f64) -> bool {
    let v = vx.hypot(vy);
    if v <= 1e-6 {
        return false;
    }
    let (ux, uy) = ((vx / v) as f32, (vy / v) as f32);
    let horizon = 0.02 + v as f32 * 0.3;
    // Only points within the margin plus the sweep can matter (the
    // footprint distance changes by at most the distance moved).
    let now = field::within(beams, margin)
        .map(|b| signed_distance(b.x_m, b.y_m))
        .fold(f32::INFINITY, f32::min);
    let swept = field::within(beams, margin + horizon)
        .filter(|b| b.x_m * ux + b.y_m * uy > 0.0)
        .map(|b| footprint_distance_along(b.x_m, b.y_m, ux, uy, horizon))
        .fold(f32::INFINITY, f32::min);
    // Closer than `HOLD_OFF_M` to something, the slide the sweep above
    // allows may not head towards it: past a round thing or a corner it
    // would creep in a millimetre a tick, into a person.
    let towards = now < HOLD_OFF_M
        && field::within(beams, HOLD_OFF_M).any(|b| {
            let (nx, ny) = field::away_from_footprint(b.x_m, b.y_m);
            nx * ux + ny * uy > SLIDE_TOWARDS
        });
    towards || (swept < margin && swept < now - 1e-3)
}

/// How close the slide along something may bring the footprint to it, m.
const HOLD_OFF_M: f32 = 0.005;

/// Closer than [`HOLD_OFF_M`], the most a motion may head towards a point
/// seen (the cosine of its angle to the way from the footprint to the
/// point): about 1°, so that sliding along a wall is not stopped by the
/// wall's roughness.
const SLIDE_TOWARDS: f32 = 0.02;

/// Distance from the footprint swept `horizon` metres along (ux, uy) to a
/// point, signed as [`signed_distance`].
fn footprint_distance_along(x: f32, y: f32, ux: f32, uy: f32, horizon: f32) -> f32 {
    // Sample the sweep: the footprint moved 0, ¼, ½, ¾, 1 of the way.
    (0..=4)
        .map(|k| {
            let s = horizon * k as f32 / 4.0;
            signed_distance(x - ux * s, y - uy * s)
        })
        .fold(f32::INFINITY, f32::min)
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::tests::beam;

    #[test]
    fn a_point_at_the_footprint_does_not_let_every_motion_pass() {
        // Hallway seed 56: a box alongside PICO's left side, its scan a
        // millimetre inside the footprint.
        let beams: Vec<Beam> = (0..=30)
            .map(|k| beam(-0.25 + 0.02 * k as f32, field::HALF_WIDTH_M - 0.001))
            .collect();
        let margin = 0.015;
        // A turn either way swings a corner into the box.
        assert!(turn_blocked(margin, &beams, 0.5));
        assert!(turn_blocked(margin, &beams, -0.5));
        assert!(turns_into(margin, &beams, (0.1, 0.0, 0.5)));
        // Pressing into it is stopped; sliding away from it is free.
        assert!(blocks(margin, &beams, 0.0, 0.1));
        assert!(!blocks(margin, &beams, 0.0, -0.1));
        // Off it by a few millimetres, along it is free, and a turn that
        // keeps clear of it too.
        let off: Vec<Beam> = beams.iter().map(|b| beam(b.x_m, b.y_m + 0.006)).collect();
        assert!(!blocks(margin, &off, 0.3, 0.0));
        assert!(!turns_into(margin, &off, (0.3, 0.0, 0.0)));
    }

    #[test]
    fn a_motion_is_unseen_beyond_the_laser_s_widest_bearing() {
        // A laser seeing to ±2 rad.
        let seen: Vec<Beam> = [-2.0f32, 0.0, 2.0]
            .iter()
            .map(|a| Beam {
                x_m: a.cos(),
                y_m: a.sin(),
                range_m: 1.0,
                index: 0,
            })
            .collect();
        let widest = crate::memory::widest_bearing(&seen);
        let unseen = |vx, vy| unseen_way(widest, 1.75, vx, vy);
        assert!(!unseen(0.3, 0.0));
        assert!(!unseen(0.0, -0.3));
        assert!(!unseen(0.0, 0.0));
        assert!(unseen(-0.3, 0.0));
        assert!(unseen(-0.1, 0.2), "2.03 rad, behind-left");
        assert!(!unseen(-0.1, 0.3), "1.89 rad: in view");
        // No return at the edges: the view the laser always has.
        assert!(!unseen_way(0.0, 1.75, -0.1, 0.6), "1.74 rad");
        assert!(unseen_way(0.0, 1.75, -0.1, 0.5), "1.77 rad");
    }
}
