//! The recovery motion: what drive does when PICO must move and what it was
//! asked to do cannot (the supervisor escalated a standstill, or the
//! footprint stop has held every request back for a while). It is chosen
//! from what is safe now, in this order:
//!
//! 1. a turn in place, when nothing is within the recovery clearance of the
//!    footprint (turning shows the laser something new);
//! 2. a slow slide in whichever of 16 directions within the laser's view the
//!    footprint can move farthest (sideways off a wall, ahead out of a
//!    corner); of directions with about as much room, the one most directly
//!    away from the nearest thing seen;
//! 3. a turn in place the footprint stop allows (a few degrees may free a
//!    corner caught on a jamb);
//! 4. a slow slide back the way PICO came (its own last positions: the
//!    footprint has just been there), which the laser does not see.
//!
//! When none is safe, drive says so and stays still: the supervisor's
//! escalation and the mission's own recovery still act.
//!
//! A slide is judged as the base will make it: raised along its own
//! direction until every axis it moves on clears that axis's static
//! friction ([`executable`]). A slower component would not move the base
//! on its axis, and the slide would go elsewhere than was judged safe.

use crate::field;
use crate::follow::free_along;
use pico_ipc_types::Beam;

/// A recovery motion, robot frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Motion {
    /// Turn in place at this rate, rad/s.
    Turn(f64),
    /// Slide at this velocity (vx, vy), m/s.
    Slide(f64, f64),
}

/// How far a slide is looked along, at most, m: farther room than this does
/// not make one direction better than another.
const SLIDE_LOOK_M: f32 = 0.6;
/// A slide needs at least this much room, m.
const SLIDE_ROOM_M: f32 = 0.04;
/// How many directions a slide is tried in.
const SLIDE_DIRECTIONS: usize = 16;

/// What a recovery may do: the turn rate, the slide speed, the clearance a
/// free turn needs, and how far off the heading the laser sees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecoveryLimits {
    /// Rate of a turn in place, rad/s.
    pub turn_radps: f64,
    /// Speed of a slide, m/s.
    pub slide_mps: f64,
    /// A turn needs nothing within this of the footprint to be free, m.
    pub clearance_m: f32,
    /// A slide within this of the heading is one the laser looks along, rad.
    pub view_rad: f64,
    /// The base's static friction forward and sideways, m/s: a slower
    /// component does not move it on that axis.
    pub min_speed_mps: (f64, f64),
}

/// The slide `(vx, vy)` as the base can make it: raised along its own
/// direction until each axis it moves on clears its friction, at most to
/// twice the slide speed; an axis that would need more is left out (the
/// base would not move on it at a slide's speed).
pub fn executable(lim: &RecoveryLimits, vx: f64, vy: f64) -> (f64, f64) {
    // Rounding leaves 1e-17 of a unit vector's other axis: none.
    let mut v = [vx, vy].map(|c| if c.abs() > 1e-9 { c } else { 0.0 });
    let min = [lim.min_speed_mps.0, lim.min_speed_mps.1];
    let cap = 2.0 * lim.slide_mps;
    loop {
        let need = |i: usize| {
            if v[i].abs() > 1e-9 && v[i].abs() < min[i] {
                min[i] / v[i].abs()
            } else {
                1.0
            }
        };
        let s = need(0).max(need(1));
        if v[0].hypot(v[1]) * s <= cap + 1e-12 {
            return (v[0] * s, v[1] * s);
        }
        // The axis that needs the most is left out; the rest is tried again.
        let worst = usize::from(need(1) > need(0));
        if v[1 - worst].abs() <= 1e-9 {
            return (0.0, 0.0);
        }
        v[worst] = 0.0;
    }
}

/// Chooses a recovery motion from `beams`; `turn_ok(w)` and `slide_ok(vx,
/// vy)` say whether the footprint stop allows a motion; `came_from` is the
/// robot-frame direction back to where PICO just was, if it moved. `None`
/// when no motion is safe.
pub fn choose(
    lim: &RecoveryLimits,
    beams: &[Beam],
    came_from: Option<(f64, f64)>,
    turn_ok: impl Fn(f64) -> bool,
    slide_ok: impl Fn(f64, f64) -> bool,
) -> Option<Motion> {
    let free = field::within(beams, lim.clearance_m)
        .all(|b| field::footprint_distance(b.x_m, b.y_m) > lim.clearance_m);
    if lim.turn_radps > 0.0 && free {
        return Some(Motion::Turn(lim.turn_radps));
    }
    let seen_slide = (lim.slide_mps > 0.0)
        .then(|| slide(lim, beams, &slide_ok))
        .flatten();
    let turn = [lim.turn_radps, -lim.turn_radps]
        .into_iter()
        .find(|&w| w != 0.0 && turn_ok(w))
        .map(Motion::Turn);
    let back = came_from
        .filter(|_| lim.slide_mps > 0.0)
        .map(|(ux, uy)| executable(lim, ux * lim.slide_mps, uy * lim.slide_mps))
        .filter(|&(vx, vy)| (vx, vy) != (0.0, 0.0) && slide_ok(vx, vy))
        .map(|(vx, vy)| Motion::Slide(vx, vy));
    seen_slide.or(turn).or(back)
}

/// The best slide the laser looks along (see the module's doc), if any.
fn slide(
    lim: &RecoveryLimits,
    beams: &[Beam],
    slide_ok: &impl Fn(f64, f64) -> bool,
) -> Option<Motion> {
    let away = beams
        .iter()
        .min_by(|a, b| {
            field::footprint_distance(a.x_m, a.y_m)
                .total_cmp(&field::footprint_distance(b.x_m, b.y_m))
        })
        .map_or((0.0, 0.0), |b| {
            let (ax, ay) = field::away_from_footprint(b.x_m, b.y_m);
            (-f64::from(ax), -f64::from(ay))
        });
    (0..SLIDE_DIRECTIONS)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / SLIDE_DIRECTIONS as f64;
            (a, a.cos(), a.sin())
        })
        .filter(|&(a, _, _)| pico_world::wrap_angle(a).abs() <= lim.view_rad)
        .map(|(_, ux, uy)| executable(lim, ux * lim.slide_mps, uy * lim.slide_mps))
        .filter(|&(vx, vy)| (vx, vy) != (0.0, 0.0) && slide_ok(vx, vy))
        .map(|(vx, vy)| {
            let n = vx.hypot(vy);
            let (ux, uy) = (vx / n, vy / n);
            let room = free_along(beams, ux as f32, uy as f32).min(SLIDE_LOOK_M);
            (
                f64::from(room) + 0.05 * (ux * away.0 + uy * away.1),
                room,
                vx,
                vy,
            )
        })
        .filter(|&(_, room, _, _)| room >= SLIDE_ROOM_M)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, _, vx, vy)| Motion::Slide(vx, vy))
}

/// Whether `motion` is still safe.
pub fn still_ok(
    motion: Motion,
    turn_ok: impl Fn(f64) -> bool,
    slide_ok: impl Fn(f64, f64) -> bool,
) -> bool {
    match motion {
        Motion::Turn(w) => turn_ok(w),
        Motion::Slide(vx, vy) => slide_ok(vx, vy),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lim() -> RecoveryLimits {
        RecoveryLimits {
            turn_radps: 0.4,
            slide_mps: 0.08,
            clearance_m: 0.1,
            view_rad: 1.75,
            min_speed_mps: (0.035, 0.055),
        }
    }

    #[test]
    fn a_slide_is_raised_along_its_direction_past_each_axis_s_friction() {
        let l = lim();
        // 22.5 degrees off the heading: the side component is below the
        // sideways friction; both are raised, the direction kept.
        let (vx, vy) = executable(&l, 0.0739, -0.0306);
        assert!(vy.abs() >= 0.055 - 1e-12 && vx >= 0.035, "{vx} {vy}");
        assert!(((vy / vx) - (-0.0306 / 0.0739)).abs() < 1e-9, "{vx} {vy}");
        // A component too small to raise within twice the slide speed is
        // left out: the base would not move on that axis.
        assert_eq!(executable(&l, 0.08, 0.005), (0.08, 0.0));
        assert_eq!(executable(&l, 0.0, -0.08), (0.0, -0.08));
        assert_eq!(executable(&l, 0.0, 0.0), (0.0, 0.0));
        // Every slide chosen is one the base can make.
        let wall: Vec<Beam> = (0..30).map(|i| pt(0.22, -0.5 + i as f32 * 0.03)).collect();
        if let Some(Motion::Slide(vx, vy)) = choose(&l, &wall, None, |_| false, |_, _| true) {
            for (v, m) in [(vx, 0.035), (vy, 0.055)] {
                assert!(v == 0.0 || v.abs() >= m - 1e-12, "{vx} {vy}");
            }
        } else {
            panic!("no slide");
        }
    }

    use crate::tests::beam as pt;

    #[test]
    fn in_the_open_it_turns() {
        assert_eq!(
            choose(&lim(), &[pt(2.0, 0.0)], None, |_| true, |_, _| true),
            Some(Motion::Turn(0.4))
        );
    }

    #[test]
    fn near_a_wall_it_slides_off_it_where_the_laser_sees_room() {
        // A wall along the left side, close: it slides right, off it.
        let wall: Vec<Beam> = (0..30).map(|i| pt(-0.3 + i as f32 * 0.03, 0.21)).collect();
        let m = choose(&lim(), &wall, None, |_| true, |_, _| true);
        let Some(Motion::Slide(vx, vy)) = m else {
            panic!("{m:?}");
        };
        assert!(vy < -0.05 && vx.abs() < 0.04, "{vx} {vy}");
    }

    #[test]
    fn wedged_in_a_doorway_it_backs_out_the_way_it_came() {
        // Jambs close on both sides and something ahead: no slide the laser
        // sees and no turn is safe; it backs out the way it came.
        let mut jambs: Vec<Beam> = (0..10).map(|i| pt(0.1 + i as f32 * 0.02, 0.21)).collect();
        jambs.extend((0..10).map(|i| pt(0.1 + i as f32 * 0.02, -0.21)));
        jambs.push(pt(0.2, 0.0));
        let backwards = |vx: f64, _: f64| vx < 0.0;
        let m = choose(&lim(), &jambs, Some((-1.0, 0.0)), |_| false, backwards);
        let Some(Motion::Slide(vx, vy)) = m else {
            panic!("{m:?}");
        };
        assert!(vx < -0.07 && vy.abs() < 1e-9, "backs out: {vx} {vy}");
        // Without a way it came, nothing is safe.
        assert_eq!(choose(&lim(), &jambs, None, |_| false, backwards), None);
    }

    #[test]
    fn with_no_safe_motion_at_all_it_says_none() {
        let none = choose(
            &lim(),
            &[pt(0.2, 0.0)],
            Some((-1.0, 0.0)),
            |_| false,
            |_, _| false,
        );
        assert_eq!(none, None);
    }
}
