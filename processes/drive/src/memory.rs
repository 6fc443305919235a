//! What drive remembers of the points near the footprint that the laser no
//! longer sees. The laser covers ±2 rad; a turn in place swings the rear
//! corners through what PICO passed a moment ago (a door jamb beside it),
//! which the footprint stop must still know about.

use crate::field;
use pico_ipc_types::{Beam, Track};
use pico_world::{Pose2, Vec2};

/// Points of a moving thing (near a track the tracker saw move) are
/// remembered this long: a person who walked on behind PICO may hold its
/// turns back that long. Other points (a wall, a jamb, a box) are kept until
/// the laser looks at them again or PICO has left them [`FAR_M`] behind:
/// they do not walk off, and PICO may stand beside one, slowly turning, for
/// longer than any time limit (a jamb forgotten is hit).
pub(crate) const KEEP_S: f64 = 10.0;
/// A remembered point this far from the footprint is forgotten, m.
pub(crate) const FAR_M: f32 = 1.0;
/// A point this close to a moving track's edge is that thing's, m.
const ON_TRACK_M: f32 = 0.1;
/// Remembered points are kept at least this far apart, m.
const SPACING_M: f64 = 0.015;
/// Points within this of the footprint are remembered, m: as far as a
/// corner reaches beyond the footprint's sides when it turns (half the
/// diagonal, 0.27 m, less half the depth, 0.175 m), and as far again as
/// PICO may slide towards a point after it went out of view before turning
/// (backing out of a passage, sliding along a box).
pub(crate) const REACH_M: f32 = 0.3;
/// A remembered point is forgotten only once it is this far inside the
/// laser's view and not seen (at the view's edge a beam may just miss it),
/// rad.
pub(crate) const EDGE_RAD: f32 = 0.05;

/// A remembered point, in the map frame.
#[derive(Debug, Clone, Copy)]
struct Remembered {
    /// When it was seen, s.
    t_s: f64,
    at: Vec2,
    /// Whether it lay on a moving thing (forgotten after [`KEEP_S`]).
    moving: bool,
}

/// Points near the footprint, in the map frame, with when they were seen.
#[derive(Debug, Clone, Default)]
pub struct NearMemory {
    points: Vec<Remembered>,
    /// The widest bearing of the last scan taken in ([`widest_bearing`]).
    widest: f32,
}

impl NearMemory {
    /// The widest bearing a beam of the last scan came back from, rad: how
    /// far round the laser looked.
    pub fn widest(&self) -> f32 {
        self.widest
    }

    /// Takes in the scan seen from `pose` (map frame) at `t_s` and returns
    /// the remembered points that are now outside the laser's view (beyond
    /// the widest bearing a beam came back from, less [`EDGE_RAD`]), in the
    /// robot frame. Points well in view are not kept: the scan shows them
    /// again, or they are gone.
    /// Without a pose nothing is remembered. `movers` are this scan's tracks
    /// seen moving (robot frame): the points on them are forgotten after
    /// [`KEEP_S`], the others only once back in view or [`FAR_M`] away.
    pub fn update(
        &mut self,
        pose: Option<Pose2>,
        beams: &[Beam],
        movers: &[Track],
        t_s: f64,
    ) -> Vec<Beam> {
        self.widest = widest_bearing(beams);
        let Some(pose) = pose else {
            self.points.clear();
            return Vec::new();
        };
        let view = self.widest - EDGE_RAD;
        let frame = pose.frame();
        let out_of_view = |p: Vec2| {
            let l = frame.to_local(p);
            l.y.atan2(l.x).abs() as f32 >= view
        };
        // A point the footprint now covers is not there (PICO stands
        // there): it was remembered a few millimetres off, as a pose is
        // known, and would tell the stops PICO already touches something.
        self.points.retain(|r| {
            let l = frame.to_local(r.at);
            let d = field::footprint_distance(l.x as f32, l.y as f32);
            (!r.moving || t_s - r.t_s <= KEEP_S) && out_of_view(r.at) && d > 0.0 && d <= FAR_M
        });
        let hidden: Vec<Beam> = self
            .points
            .iter()
            .map(|r| {
                let l = frame.to_local(r.at);
                Beam {
                    x_m: l.x as f32,
                    y_m: l.y as f32,
                    range_m: l.norm() as f32,
                    index: u32::MAX,
                }
            })
            .collect();
        for b in field::within(beams, REACH_M) {
            let w = frame.to_world(Vec2::new(f64::from(b.x_m), f64::from(b.y_m)));
            if self
                .points
                .iter()
                .all(|r| r.at.metric_distance(&w) > SPACING_M)
            {
                let moving = movers
                    .iter()
                    .any(|t| (b.x_m - t.x_m).hypot(b.y_m - t.y_m) <= t.radius_m + ON_TRACK_M);
                self.points.push(Remembered { t_s, at: w, moving });
            }
        }
        hidden
    }
}

/// The widest bearing `|atan2(y, x)|` of the beams (0 for none), exactly as
/// folding `f32::max` over every beam's gives it, with `atan2` evaluated only
/// for the beams whose bearing is within [`CANDIDATE_RAD`] of the widest.
/// Which those are is decided on `x·|x| / (x² + y²)`, which falls as the
/// bearing's magnitude grows; `atan2f` is within a few ulp of the true
/// bearing, so no other beam's can come out larger.
pub(crate) fn widest_bearing(beams: &[Beam]) -> f32 {
    // The signed squared cosine of the bearing; NaN for a beam with a NaN,
    // for (0, 0) and for one infinite on both axes. Those are always
    // evaluated (below), and are left out of finding the widest.
    let key = |b: &Beam| {
        let (x, y) = (f64::from(b.x_m), f64::from(b.y_m));
        x * x.abs() / (x * x + y * y)
    };
    let Some(lowest) = beams
        .iter()
        .map(key)
        .filter(|k| !k.is_nan())
        .reduce(f64::min)
    else {
        return 0.0;
    };
    // The key of the bearing CANDIDATE_RAD narrower than the widest.
    let widest = lowest.signum() * lowest.abs().sqrt();
    let edge = (widest.clamp(-1.0, 1.0).acos() - CANDIDATE_RAD)
        .max(0.0)
        .cos();
    let threshold = edge * edge.abs();
    beams
        .iter()
        .filter(|b| {
            let k = key(b);
            k.is_nan() || k <= threshold
        })
        .map(|b| b.y_m.atan2(b.x_m).abs())
        .fold(0.0f32, f32::max)
}

/// How close to the widest bearing a beam's must be for `atan2` to be
/// evaluated, rad: a thousand times more than `atan2f`'s error.
const CANDIDATE_RAD: f64 = 1e-3;

#[cfg(test)]
mod tests {
    use super::*;

    use crate::tests::beam;

    /// The fold over every beam, as `update` computed it before.
    fn widest_by_folding(beams: &[Beam]) -> f32 {
        beams
            .iter()
            .map(|b| b.y_m.atan2(b.x_m).abs())
            .fold(0.0f32, f32::max)
    }

    #[test]
    fn the_widest_bearing_is_exactly_the_fold_over_every_beam() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        for case in 0..2000 {
            let n = rng.gen_range(0..400);
            // Scans of every kind: the laser's ±2 rad, the whole circle
            // (remembered points behind), ties, duplicates, the origin, NaN.
            let span = if case % 2 == 0 {
                2.0
            } else {
                std::f32::consts::PI
            };
            let mut beams: Vec<Beam> = (0..n)
                .map(|_| {
                    let a: f32 = rng.gen_range(-span..=span);
                    let r: f32 = rng.gen_range(0.01..10.0);
                    beam(r * a.cos(), r * a.sin())
                })
                .collect();
            if case % 7 == 0 && n > 0 {
                let twin = beams[0];
                beams.push(beam(twin.x_m * 2.0, twin.y_m * 2.0));
                beams.push(twin);
            }
            if case % 11 == 0 {
                beams.push(beam(0.0, 0.0));
                beams.push(beam(f32::NAN, 1.0));
                beams.push(beam(-1.0, 0.0));
                beams.push(beam(-1.0, -0.0));
            }
            if case % 13 == 0 {
                beams.push(beam(f32::INFINITY, f32::INFINITY));
                beams.push(beam(f32::NEG_INFINITY, 1.0));
                beams.push(beam(0.5, f32::INFINITY));
            }
            let (got, want) = (widest_bearing(&beams), widest_by_folding(&beams));
            assert_eq!(
                got.to_bits(),
                want.to_bits(),
                "case {case}: {got} != {want}"
            );
        }
        assert_eq!(widest_bearing(&[]), 0.0);
        assert_eq!(widest_bearing(&[beam(0.0, 0.0)]), 0.0);
    }

    /// A person walking at 0.3 m/s along x.
    fn person(x: f32, y: f32) -> Track {
        crate::tests::tracked_person(x, y, 0.3, 0.0)
    }

    #[test]
    fn a_jamb_turned_out_of_view_is_remembered_until_seen_again_or_left_behind() {
        let mut m = NearMemory::default();
        // A jamb 0.27 m to the left; the laser sees to ±2 rad (a wall far
        // ahead at both edges).
        let edges = [beam(-0.8, 1.8), beam(-0.8, -1.8)];
        let mut scan = vec![beam(0.0, 0.27)];
        scan.extend(edges);
        let at = |x, y, yaw| Some(Pose2::new(x, y, yaw));
        assert!(m.update(at(0.0, 0.0, 0.0), &scan, &[], 0.0).is_empty());
        // Turned 1 rad clockwise: the jamb is now at bearing 2.57 rad, behind
        // the laser's view; it is still there, in the new frame.
        let hidden = m.update(at(0.0, 0.0, -1.0), &edges, &[], 0.5);
        assert_eq!(hidden.len(), 1);
        let (x, y) = (hidden[0].x_m, hidden[0].y_m);
        assert!((x + 0.27 * 1.0f32.sin()).abs() < 1e-4, "{x}");
        assert!((y - 0.27 * 1.0f32.cos()).abs() < 1e-4, "{y}");
        // A jamb does not walk off: PICO turning slowly beside it for a
        // minute still knows it is there.
        assert_eq!(m.update(at(0.0, 0.0, -1.0), &edges, &[], 60.0).len(), 1);
        // Left 1 m behind: forgotten.
        assert_eq!(m.update(at(1.3, 0.0, -1.0), &edges, &[], 60.1).len(), 0);
        // Back in view and not seen: gone at once.
        let mut m = NearMemory::default();
        m.update(at(0.0, 0.0, 0.0), &scan, &[], 0.0);
        assert_eq!(m.update(at(0.0, 0.0, -1.0), &edges, &[], 0.1).len(), 1);
        assert!(m.update(at(0.0, 0.0, 0.0), &edges, &[], 0.2).is_empty());
    }

    #[test]
    fn a_remembered_point_the_footprint_now_covers_is_dropped() {
        // A box side 5 mm left of the footprint, turned out of view; then the
        // pose says PICO is 1 cm nearer it (a localiser's jitter): the point
        // would lie inside the footprint, where nothing can be.
        let mut m = NearMemory::default();
        let edges = [beam(-0.8, 1.8), beam(-0.8, -1.8)];
        let mut scan = vec![beam(0.0, 0.21)];
        scan.extend(edges);
        m.update(Some(Pose2::new(0.0, 0.0, 0.0)), &scan, &[], 0.0);
        let turned = m.update(Some(Pose2::new(0.0, 0.0, -1.0)), &edges, &[], 0.1);
        assert_eq!(turned.len(), 1);
        let nearer = m.update(Some(Pose2::new(0.0, 0.01, -1.0)), &edges, &[], 0.2);
        assert!(nearer.is_empty(), "{nearer:?}");
    }

    #[test]
    fn a_person_turned_out_of_view_is_forgotten_after_a_while() {
        let mut m = NearMemory::default();
        let edges = [beam(-0.8, 1.8), beam(-0.8, -1.8)];
        let mut scan = vec![beam(0.0, 0.27)];
        scan.extend(edges);
        let turned = Some(Pose2::new(0.0, 0.0, -1.0));
        // The point lies on a person the tracker saw move.
        m.update(
            Some(Pose2::new(0.0, 0.0, 0.0)),
            &scan,
            &[person(0.0, 0.4)],
            0.0,
        );
        assert_eq!(m.update(turned, &edges, &[], 9.9).len(), 1);
        assert_eq!(m.update(turned, &edges, &[], 10.1).len(), 0);
    }
}
