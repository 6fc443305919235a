//! People who walked out of the laser's view. The laser covers ±2 rad; a
//! person who walks on behind PICO, or stops there (waiting for it to make
//! way), is no longer in the scan, and the tracker drops them within half a
//! second. Drive keeps each as a ghost where they would be had they walked
//! on as they did, until they would have come [`STAND_OFF_M`] from the
//! footprint (where a person stops), for as long as drive remembers a
//! person's points ([`KEEP_S`]), and the stops judge its edge as they judge
//! a wall's: a rear corner swung or slid into the place behind PICO
//! where someone stands is a bump the laser could not see coming.

use crate::field;
use crate::memory::{FAR_M, KEEP_S};
use pico_ipc_types::{Beam, Track};
use pico_world::geometry::rotate;
use pico_world::{Pose2, Vec2};

/// A ghost walks on as its person did for at most this long, s.
const WALK_ON_S: f64 = 3.0;
/// A ghost stops this far from the footprint, m: as near as people come.
const STAND_OFF_M: f32 = 0.1;
/// Points on a ghost's edge given to the stops.
const EDGE_POINTS: usize = 16;
/// The step of a ghost's walk, s.
const STEP_S: f64 = 0.1;

/// A person last seen moving, in the map frame.
#[derive(Debug, Clone, Copy)]
struct Ghost {
    id: u32,
    /// Where they are thought to be now.
    at: Vec2,
    velocity: Vec2,
    radius_m: f32,
    seen_s: f64,
    /// When `at` was last walked on.
    walked_s: f64,
}

/// The people who walked out of view.
#[derive(Debug, Clone, Default)]
pub struct Ghosts {
    list: Vec<Ghost>,
}

impl Ghosts {
    /// Takes in this scan's tracks seen moving (`movers`, robot frame),
    /// seen from `pose` (map frame) at `t_s`, with the laser looking to
    /// `view` rad either side, and returns points on the edge of every
    /// ghost now out of view (robot frame). A ghost whose place comes back
    /// into view, or that the footprint overlaps, is dropped: the tracker
    /// shows them again if they are there. Without a pose nothing is kept.
    pub fn update(
        &mut self,
        pose: Option<Pose2>,
        movers: &[Track],
        view: f32,
        t_s: f64,
    ) -> Vec<Beam> {
        let Some(pose) = pose else {
            self.list.clear();
            return Vec::new();
        };
        let frame = pose.frame();
        for t in movers {
            let ghost = Ghost {
                id: t.id,
                at: frame.to_world(Vec2::new(f64::from(t.x_m), f64::from(t.y_m))),
                velocity: rotate(
                    Vec2::new(f64::from(t.vx_mps), f64::from(t.vy_mps)),
                    pose.yaw,
                ),
                radius_m: t.radius_m,
                seen_s: t_s,
                walked_s: t_s,
            };
            match self.list.iter_mut().find(|g| g.id == t.id) {
                Some(g) => *g = ghost,
                None => self.list.push(ghost),
            }
        }
        let local = |p: Vec2| {
            let l = frame.to_local(p);
            (l.x as f32, l.y as f32)
        };
        let mut points = Vec::new();
        self.list.retain_mut(|g| {
            if g.seen_s == t_s {
                return true;
            }
            walk_on(g, t_s, &local);
            let (x, y) = local(g.at);
            let gap = field::footprint_distance(x, y) - g.radius_m;
            // One the footprint overlaps is not there (PICO stands there).
            let keep =
                t_s - g.seen_s <= KEEP_S && y.atan2(x).abs() >= view && gap > 0.0 && gap <= FAR_M;
            if keep {
                points.extend((0..EDGE_POINTS).map(|k| {
                    let a = std::f32::consts::TAU * k as f32 / EDGE_POINTS as f32;
                    let (px, py) = (x + g.radius_m * a.cos(), y + g.radius_m * a.sin());
                    Beam {
                        x_m: px,
                        y_m: py,
                        range_m: px.hypot(py),
                        index: u32::MAX,
                    }
                }));
            }
            keep
        });
        points
    }
}

/// Walks `g` on to `t_s` as they walked when last seen, for at most
/// [`WALK_ON_S`] after that, as a person does: a step that would bring them
/// nearer than [`STAND_OFF_M`] to the footprint where it is now is not
/// taken (`local` gives a map point in the robot frame).
fn walk_on(g: &mut Ghost, t_s: f64, local: &impl Fn(Vec2) -> (f32, f32)) {
    let until = t_s.min(g.seen_s + WALK_ON_S);
    let walk = until - g.walked_s;
    if walk <= 0.0 {
        return;
    }
    let steps = (walk / STEP_S).ceil().max(1.0);
    let step = g.velocity * (walk / steps);
    for _ in 0..steps as usize {
        let (x, y) = local(g.at + step);
        if field::footprint_distance(x, y) - g.radius_m < STAND_OFF_M {
            break;
        }
        g.at += step;
    }
    g.walked_s = until;
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::tests::tracked_person as person;

    const VIEW: f32 = 1.95;

    #[test]
    fn a_person_walking_on_behind_pico_is_kept_where_they_would_stop() {
        let mut g = Ghosts::default();
        let at = Some(Pose2::new(0.0, 0.0, 0.0));
        // Seen behind-left, walking towards PICO's back at 0.35 m/s: no
        // ghost while seen.
        let seen = [person(-1.0, 1.0, 0.25, -0.25)];
        assert!(g.update(at, &seen, VIEW, 0.0).is_empty());
        // Out of view: where they walked on to, 0.5 s later.
        let p = g.update(at, &[], VIEW, 0.5);
        assert_eq!(p.len(), EDGE_POINTS);
        let cy = p.iter().map(|b| b.y_m).sum::<f32>() / p.len() as f32;
        assert!((cy - 0.875).abs() < 0.01, "{cy}");
        // Long after: stopped short of the footprint, not walked into it.
        let p = g.update(at, &[], VIEW, 5.0);
        let nearest = p
            .iter()
            .map(|b| field::footprint_distance(b.x_m, b.y_m))
            .fold(f32::INFINITY, f32::min);
        assert!((0.05..0.15).contains(&nearest), "{nearest}");
        // Forgotten after KEEP_S.
        assert!(g.update(at, &[], VIEW, 10.5).is_empty());
    }

    #[test]
    fn a_ghost_back_in_view_or_far_behind_is_dropped() {
        let mut g = Ghosts::default();
        let seen = [person(-0.6, 0.0, 0.0, 0.0)];
        let at = |x, yaw| Some(Pose2::new(x, 0.0, yaw));
        g.update(at(0.0, 0.0), &seen, VIEW, 0.0);
        assert_eq!(g.update(at(0.0, 0.0), &[], VIEW, 0.1).len(), EDGE_POINTS);
        // PICO turned round: the place is in view and nobody is there.
        assert!(g.update(at(0.0, 3.0), &[], VIEW, 0.2).is_empty());
        assert!(g.update(at(0.0, 0.0), &[], VIEW, 0.3).is_empty());
        // Another, left behind as PICO drove on.
        g.update(at(0.0, 0.0), &seen, VIEW, 1.0);
        assert!(g.update(at(2.0, 0.0), &[], VIEW, 1.1).is_empty());
        // No pose: nothing kept.
        g.update(at(0.0, 0.0), &seen, VIEW, 2.0);
        assert!(g.update(None, &[], VIEW, 2.1).is_empty());
        assert!(g.update(at(0.0, 0.0), &[], VIEW, 2.2).is_empty());
    }
}
