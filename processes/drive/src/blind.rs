//! The space behind PICO that the laser does not see, and where someone may
//! stand unseen. The laser covers ±2 rad; a person who walks up behind PICO
//! is never in its view, and stops [`STAND_OFF_M`] from the footprint. A turn
//! in place keeps the footprint within its half diagonal of the centre,
//! which is nearer than anyone standing off behind (the half depth plus the
//! stand-off: 5.5 mm more): it cannot reach them. A turn while translating
//! can: the centre moves, and the turn swings a rear corner back, a quarter
//! of a metre a second at full rate (hallway seed 78: PICO sliding left
//! while turning swept its rear-left corner into a person who had walked up
//! behind it).
//!
//! Drive therefore keeps the **blind ring**: wherever a person could stand
//! [`STAND_OFF_M`] off the footprint wholly out of the laser's view (behind
//! PICO's back and round its rear corners; beside it they would be seen),
//! a person of the least size is put there, and kept where they were put
//! until any of them would be in view (the scan then shows whether they
//! are there), the footprint overlaps them, or PICO has left them behind.
//! The stops keep every turn while translating, and every slide along a
//! route, from reaching any of them; a recovery motion reaches them only
//! when no other is safe, after a wait (hallway seed 70: backing out the
//! way it came, PICO slid into someone who had walked up behind it). The
//! mission's own motions and a docking are not held, and the ring is put
//! anew after them. Kept where they were put, they bound how
//! far those motions take PICO towards what it has not seen, over any
//! number of ticks, to the stand-off itself. The ring is kept in a frame
//! that follows the base's odometry ([`RingFrame`]): the localiser's pose
//! moves by millimetres from tick to tick.
//!
//! A turn in place after PICO slid towards someone of the ring is not held:
//! the stand-off a turn in place leaves is 5.5 mm, and judging it against
//! the ring, PICO held back from nearly every turn it started after
//! turning in place (the people put behind it come round to its rear
//! corners), and the open hospital's runs took a fifth longer.

use crate::field::{self, HALF_DEPTH_M, HALF_WIDTH_M};
use crate::ghosts::STAND_OFF_M;
use pico_ipc_types::Beam;
use pico_world::{Pose2, Vec2};

/// The least radius of a person, m: a body is at least 0.3 m across.
pub(crate) const PERSON_RADIUS_M: f32 = 0.15;
/// The people of the ring are put about this far apart along it, m: a
/// corner of the footprint passing between two comes within a millimetre
/// and a half of the line they stand on.
const SPACING_M: f64 = 0.04;
/// Someone left this much farther from the footprint than the stand-off is
/// dropped, m: the ring put since is nearer.
const LEFT_BEHIND_M: f32 = 0.02;
/// How near the footprint may come to someone of the ring, m: less than
/// the gap a turn in place leaves to one put directly behind (the half
/// depth plus the stand-off, less the half diagonal: 5.5 mm).
pub(crate) const TOUCH_M: f32 = 0.005;

/// Whether a person of the least size centred at (`x`, `y`) (robot frame)
/// would be wholly beyond `view` rad either side: the laser would show
/// nothing of them.
fn unseen(x: f32, y: f32, view: f32) -> bool {
    let d = x.hypot(y);
    d > PERSON_RADIUS_M && y.atan2(x).abs() - (PERSON_RADIUS_M / d).asin() >= view
}

/// Below this translation between two odometry samples PICO did not
/// translate, m: 0.5 mm a tick is 1.5 cm/s, under what moves the base at
/// all (its static friction).
const STILL_M: f64 = 5e-4;

/// The frame the blind ring is kept in: the base's odometry, but for the
/// translations below [`STILL_M`] a sample. Wheel odometry turning in place
/// shows PICO creeping sideways (each wheel's scale a little off: about
/// 2 mm a radian in the simulator), where it does not move at all; taken
/// in, the ring drifts towards the footprint by as much as a turn in place
/// leaves it, and a turn in place is held back by nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct RingFrame {
    /// The last odometry sample and the frame's pose then.
    last: Option<(Pose2, Pose2)>,
}

impl RingFrame {
    /// Takes in the next odometry sample.
    pub fn see(&mut self, odometry: Pose2) {
        let pose = match self.last {
            Some((before, pose)) => {
                let mut d = before.delta_to(&odometry);
                if d.p.norm() < STILL_M {
                    d.p = Vec2::zeros();
                }
                pose * d
            }
            None => odometry,
        };
        self.last = Some((odometry, pose));
    }

    /// PICO's pose in the frame, once odometry came.
    pub fn pose(&self) -> Option<Pose2> {
        self.last.map(|(_, p)| p)
    }
}

/// The blind ring: the centres of the people it stands for, in the frame of
/// the poses it is given.
#[derive(Debug, Clone, Default)]
pub struct BlindRing {
    people: Vec<Vec2>,
}

impl BlindRing {
    /// Forgets the ring (PICO moved, or will move, where it does not hold).
    pub fn clear(&mut self) {
        self.people.clear();
    }

    /// Takes in PICO's pose (in the frame the ring is kept in: odometry's,
    /// else the map's) and the laser's view (`view` rad either side) and
    /// returns the centres of the ring's people, robot frame, each
    /// [`PERSON_RADIUS_M`] in radius. Without a pose nothing is kept.
    pub fn update(&mut self, pose: Option<Pose2>, view: f32) -> Vec<Beam> {
        let Some(pose) = pose else {
            self.people.clear();
            return Vec::new();
        };
        let frame = pose.frame();
        let local = |p: Vec2| {
            let l = frame.to_local(p);
            (l.x as f32, l.y as f32)
        };
        self.people.retain(|&p| {
            let (x, y) = local(p);
            let gap = field::footprint_distance(x, y) - PERSON_RADIUS_M;
            unseen(x, y, view) && gap > 0.0 && gap <= STAND_OFF_M + LEFT_BEHIND_M
        });
        for (x, y) in ring() {
            if !unseen(x, y, view) {
                continue;
            }
            let w = frame.to_world(Vec2::new(f64::from(x), f64::from(y)));
            if self
                .people
                .iter()
                .all(|p| p.metric_distance(&w) > SPACING_M / 2.0)
            {
                self.people.push(w);
            }
        }
        self.people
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

/// The centres of people [`STAND_OFF_M`] off the footprint all round, robot
/// frame, about [`SPACING_M`] apart: along its four sides and round its four
/// corners, [`PERSON_RADIUS_M`] farther out than the stand-off.
fn ring() -> impl Iterator<Item = (f32, f32)> {
    let s = STAND_OFF_M + PERSON_RADIUS_M;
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

    /// How far each of the ring's people is from the footprint.
    fn gaps(ring: &[Beam]) -> Vec<f32> {
        ring.iter()
            .map(|b| field::footprint_distance(b.x_m, b.y_m) - PERSON_RADIUS_M)
            .collect()
    }

    #[test]
    fn the_ring_stands_off_the_footprint_where_the_laser_does_not_look() {
        let mut r = BlindRing::default();
        let p = r.update(Some(Pose2::new(0.0, 0.0, 0.0)), VIEW);
        assert!(p.len() > 10, "{}", p.len());
        assert!(gaps(&p).iter().all(|g| (g - STAND_OFF_M).abs() < 1e-3));
        for b in &p {
            assert!(unseen(b.x_m, b.y_m, VIEW));
            // Behind, or round a rear corner: one beside PICO would be
            // seen.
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
    fn someone_in_view_or_left_behind_is_dropped() {
        let mut r = BlindRing::default();
        let at = |x, yaw| Some(Pose2::new(x, 0.0, yaw));
        r.update(at(0.0, 0.0), VIEW);
        // Driven on 0.1 m: the old ring behind is left, a new one put.
        let on = r.update(at(0.1, 0.0), VIEW);
        assert!(gaps(&on).iter().all(|&g| g <= STAND_OFF_M + LEFT_BEHIND_M));
        assert!(on.iter().any(|b| b.y_m.abs() < 0.03 && b.x_m < -0.42));
        // Turned round: what was behind is in view, and dropped; the ring
        // is put anew behind.
        let turned = r.update(at(0.1, std::f64::consts::PI), VIEW);
        assert!(turned.iter().all(|b| b.x_m < 0.0));
        assert!(gaps(&turned).iter().all(|g| (g - STAND_OFF_M).abs() < 1e-3));
    }

    #[test]
    fn the_ring_frame_follows_odometry_but_for_a_creep_a_turn_shows() {
        let mut f = RingFrame::default();
        let mut odo = Pose2::new(1.0, 2.0, 0.5);
        f.see(odo);
        // Turning in place, odometry creeping 0.1 mm a tick sideways.
        for _ in 0..100 {
            odo = odo * Pose2::new(0.0, 1e-4, 0.04);
            f.see(odo);
        }
        let p = f.pose().unwrap();
        assert!(p.p.metric_distance(&Vec2::new(1.0, 2.0)) < 1e-9, "{p:?}");
        assert!((p.yaw - odo.yaw).abs() < 1e-9);
        // Driving: 1 cm a tick, all of it.
        for _ in 0..10 {
            odo = odo * Pose2::new(0.01, 0.0, 0.0);
            f.see(odo);
        }
        let moved = f.pose().unwrap().p.metric_distance(&Vec2::new(1.0, 2.0));
        assert!((moved - 0.1).abs() < 1e-9, "{moved}");
    }
}
