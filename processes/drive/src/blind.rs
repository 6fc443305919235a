//! The space behind PICO that the laser does not see, and where someone may
//! stand unseen. The laser covers ±2 rad; a person who walks up behind PICO
//! is never in its view, and stops [`STAND_OFF_M`] from the footprint. A turn
//! in place keeps the footprint within its half diagonal of the centre,
//! which is just nearer than anyone standing off behind (the half depth plus
//! the stand-off: 5.5 mm more). A turn while translating, or a turn in place
//! after PICO moved, reaches them: the turn swings a rear corner back, a
//! quarter of a metre a second at full rate (hallway seed 78: PICO sliding
//! left while turning swept its rear-left corner into a person who had
//! walked up behind it; seed 61: a turn in place, a short slide, and another
//! turn in place).
//!
//! Drive therefore keeps the **blind ring**: points [`STAND_OFF_M`] off the
//! footprint behind PICO's back, where the laser does not look, each kept
//! where it was put until the laser looks there, it is no longer behind
//! PICO's back, the footprint covers it, or PICO has left it behind. The
//! stops keep every turn and slide along a route from reaching any of them
//! (the mission's own motions, a docking, a recovery motion and a step
//! aside for someone are not held, and the ring is put anew after them); kept where they were put, they bound how far those motions take
//! PICO into what it has not seen, over any number of ticks, to the
//! stand-off itself. The ring is kept in the odometry frame, which follows
//! PICO smoothly (the localiser's pose moves by millimetres from tick to
//! tick, as much as a turn in place leaves).

use crate::field::{self, HALF_DEPTH_M, HALF_WIDTH_M};
use crate::ghosts::STAND_OFF_M;
use pico_ipc_types::Beam;
use pico_world::{Pose2, Vec2};

/// The ring's points are put about this far apart, m: a corner of the
/// footprint cannot slip between two without coming within [`TOUCH_M`] of
/// one.
const SPACING_M: f64 = 0.008;
/// A point left this much farther from the footprint than the stand-off is
/// dropped, m: the ring put since is nearer.
const LEFT_BEHIND_M: f32 = 0.02;
/// How near the footprint may come to a point of the ring, m: more than
/// half the spacing, and less than the gap a turn in place leaves to a
/// point put directly behind (the half depth plus the stand-off, less the
/// half diagonal: 5.5 mm).
pub(crate) const TOUCH_M: f32 = 0.005;

/// Whether the ring's point (`x`, `y`) (robot frame) is one someone may
/// stand at unseen: behind the line of PICO's back (beside PICO, a person
/// would be seen: a body is too wide to hide in the sliver beyond the view
/// there), by more than [`TOUCH_M`] (a slide sideways does not reach it),
/// and beyond `view` rad either side.
fn hidden(x: f32, y: f32, view: f32) -> bool {
    x < -(HALF_DEPTH_M + TOUCH_M) && y.atan2(x).abs() >= view
}

/// The blind ring, in the frame of the poses it is given.
#[derive(Debug, Clone, Default)]
pub struct BlindRing {
    points: Vec<Vec2>,
}

impl BlindRing {
    /// Forgets the ring (PICO moved, or will move, where it does not hold).
    pub fn clear(&mut self) {
        self.points.clear();
    }

    /// Takes in PICO's pose (in the frame the ring is kept in: odometry's,
    /// else the map's) and the laser's view (`view` rad either side) and
    /// returns the ring's points, robot frame. Without a pose nothing is
    /// kept.
    pub fn update(&mut self, pose: Option<Pose2>, view: f32) -> Vec<Beam> {
        let Some(pose) = pose else {
            self.points.clear();
            return Vec::new();
        };
        let frame = pose.frame();
        let local = |p: Vec2| {
            let l = frame.to_local(p);
            (l.x as f32, l.y as f32)
        };
        self.points.retain(|&p| {
            let (x, y) = local(p);
            let gap = field::footprint_distance(x, y);
            hidden(x, y, view) && gap > 0.0 && gap <= STAND_OFF_M + LEFT_BEHIND_M
        });
        for (x, y) in ring() {
            if !hidden(x, y, view) {
                continue;
            }
            let w = frame.to_world(Vec2::new(f64::from(x), f64::from(y)));
            if self
                .points
                .iter()
                .all(|p| p.metric_distance(&w) > SPACING_M / 2.0)
            {
                self.points.push(w);
            }
        }
        self.points
            .iter()
            .map(|&p| {
                let (x, y) = local(p);
                Beam {
                    x_m: x,
                    y_m: y,
                    range_m: x.hypot(y),
                    index: u32::MAX,
                }
            })
            .collect()
    }
}

/// Points [`STAND_OFF_M`] off the footprint all round, robot frame, about
/// [`SPACING_M`] apart: along its four sides and round its four corners.
fn ring() -> impl Iterator<Item = (f32, f32)> {
    let s = STAND_OFF_M;
    let (hd, hw) = (HALF_DEPTH_M, HALF_WIDTH_M);
    let steps = |len: f32| ((f64::from(len) / SPACING_M).ceil() as usize).max(1);
    let side = move |(ax, ay): (f32, f32), (bx, by): (f32, f32)| {
        let n = steps((bx - ax).hypot(by - ay));
        (0..n).map(move |k| {
            let f = k as f32 / n as f32;
            (ax + (bx - ax) * f, ay + (by - ay) * f)
        })
    };
    let corner = move |(cx, cy): (f32, f32), from: f32| {
        let n = steps(s * std::f32::consts::FRAC_PI_2);
        (0..n).map(move |k| {
            let a = from + std::f32::consts::FRAC_PI_2 * k as f32 / n as f32;
            (cx + s * a.cos(), cy + s * a.sin())
        })
    };
    use std::f32::consts::{FRAC_PI_2, PI};
    side((hd + s, -hw), (hd + s, hw))
        .chain(corner((hd, hw), 0.0))
        .chain(side((hd, hw + s), (-hd, hw + s)))
        .chain(corner((-hd, hw), FRAC_PI_2))
        .chain(side((-hd - s, hw), (-hd - s, -hw)))
        .chain(corner((-hd, -hw), PI))
        .chain(side((-hd, -hw - s), (hd, -hw - s)))
        .chain(corner((hd, -hw), -FRAC_PI_2))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stops;

    const VIEW: f32 = 1.95;

    #[test]
    fn the_ring_lies_off_the_footprint_where_the_laser_does_not_look() {
        let mut r = BlindRing::default();
        let p = r.update(Some(Pose2::new(0.0, 0.0, 0.0)), VIEW);
        assert!(p.len() > 20, "{}", p.len());
        for b in &p {
            let gap = field::footprint_distance(b.x_m, b.y_m);
            assert!((gap - STAND_OFF_M).abs() < 1e-3, "{gap}");
            assert!(b.y_m.atan2(b.x_m).abs() >= VIEW);
            // Behind the back, or round a rear corner: one beside PICO
            // would be seen.
            assert!(b.x_m < -HALF_DEPTH_M, "{b:?}");
        }
        // Without a pose nothing is kept.
        assert!(r.update(None, VIEW).is_empty());
    }

    #[test]
    fn a_turn_in_place_never_reaches_the_ring_a_turn_while_sliding_does() {
        let mut r = BlindRing::default();
        let mut pose = Pose2::new(0.0, 0.0, 0.0);
        let dt = 1.0 / 30.0;
        // Turning in place, a full turn: never within reach of the ring.
        for _ in 0..200 {
            let ring = r.update(Some(pose), VIEW);
            assert!(!stops::reaches_ring(&ring, (0.0, 0.0, 1.2)));
            pose.yaw += 1.2 * dt;
        }
        // Sliding left at 0.3 m/s, a little backwards, while turning left
        // at full rate (seed 78): the ring holds the turn back within a
        // few ticks, where a person behind would stand.
        let mut r = BlindRing::default();
        let mut pose = Pose2::new(0.0, 0.0, 0.0);
        let motion = (-0.035, 0.3, 1.2);
        let held = (0..30).find(|_| {
            let ring = r.update(Some(pose), VIEW);
            if stops::reaches_ring(&ring, motion) {
                return true;
            }
            let (vx, vy, w) = motion;
            pose.p += pico_world::geometry::rotate(Vec2::new(vx, vy), pose.yaw) * dt;
            pose.yaw += w * dt;
            false
        });
        assert!(held.is_some_and(|k| k < 15), "{held:?}");
    }

    #[test]
    fn a_point_in_view_or_left_behind_is_dropped() {
        let mut r = BlindRing::default();
        let at = |x, yaw| Some(Pose2::new(x, 0.0, yaw));
        let gaps = |p: &[Beam]| -> Vec<f32> {
            p.iter()
                .map(|b| field::footprint_distance(b.x_m, b.y_m))
                .collect()
        };
        r.update(at(0.0, 0.0), VIEW);
        // Driven on 0.1 m: the old ring behind is left, a new one put.
        let on = r.update(at(0.1, 0.0), VIEW);
        assert!(gaps(&on).iter().all(|&g| g <= STAND_OFF_M + LEFT_BEHIND_M));
        assert!(on.iter().any(|b| b.x_m < -0.27 && b.y_m.abs() < 0.01));
        // Turned round: what was behind is in view, and dropped; the ring
        // is put anew behind.
        let turned = r.update(at(0.1, std::f64::consts::PI), VIEW);
        assert!(turned.iter().all(|b| b.x_m < 0.0));
        assert!(
            gaps(&turned)
                .iter()
                .all(|&g| (g - STAND_OFF_M).abs() < 1e-3)
        );
    }
}
