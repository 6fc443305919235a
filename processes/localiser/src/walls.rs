//! Wall fitting: the walls detection found, matched to the map's walls from a
//! pose, and the pose that puts them onto those walls (point-to-line least
//! squares, a few Gauss–Newton steps).
//!
//! The `corners` localiser uses it twice over the seed's method: to check a
//! corner fix (a true pose puts most long walls seen onto map walls; a
//! false corner match does not) and to keep heading and sideways position
//! corrected in corridors, where too few corners are in view.

use pico_world::geometry::{Bounds, Frame, Segment, point_in_polygon};
use pico_world::{Map, Pose2, Vec2, wrap_angle};

/// Seen walls shorter than this are not used.
pub const MIN_WALL_M: f64 = 0.4;
/// A seen wall matches a map wall within this angle.
const ANGLE_GATE_RAD: f64 = 0.12;
/// … and with both ends within this distance of the map wall's line.
const DIST_GATE_M: f64 = 0.12;
/// … and overlapping it, with this much slack at its ends.
const OVERLAP_SLACK_M: f64 = 0.15;

/// The map's walls: every wall and every cabinet side.
pub fn map_walls(map: &Map) -> Vec<Segment> {
    map.walls
        .iter()
        .chain(map.cabinets.iter().flat_map(|c| c.sides.iter()))
        .copied()
        .collect()
}

/// The closed chains the walls form (the building's outline, inner blocks);
/// chains that do not close are left out.
pub fn wall_loops(walls: &[Segment]) -> Vec<Vec<Vec2>> {
    let same = |a: Vec2, b: Vec2| a.metric_distance(&b) < 1e-6;
    let mut used = vec![false; walls.len()];
    let mut loops = Vec::new();
    for start in 0..walls.len() {
        if used[start] {
            continue;
        }
        used[start] = true;
        let mut chain = vec![walls[start].a];
        let mut end = walls[start].b;
        let closed = loop {
            if same(end, chain[0]) {
                break true;
            }
            chain.push(end);
            let next = (0..walls.len())
                .find(|&k| !used[k] && (same(walls[k].a, end) || same(walls[k].b, end)));
            let Some(k) = next else { break false };
            used[k] = true;
            end = if same(walls[k].a, end) {
                walls[k].b
            } else {
                walls[k].a
            };
        };
        if closed && chain.len() >= 3 {
            loops.push(chain);
        }
    }
    loops
}

/// Whether `p` is free space: inside an odd number of the wall `loops`
/// (inside the outline, outside the inner blocks) and in none of the
/// `blocks` (cabinets). Without loops everything is free.
pub fn is_free(p: Vec2, loops: &[Vec<Vec2>], blocks: &[Vec<Vec2>]) -> bool {
    if loops.is_empty() {
        return true;
    }
    let inside = loops.iter().filter(|l| point_in_polygon(p, l)).count();
    inside % 2 == 1 && !blocks.iter().any(|b| point_in_polygon(p, b))
}

/// The map's walls with the side they can be seen from: the unit normal
/// towards free space, or `None` when both sides are free (or neither).
/// A wall of a thick wall is seen only from its room, never through the
/// wall from its other face.
pub fn map_walls_facing(map: &Map) -> Vec<MapWall> {
    let loops = wall_loops(&map.walls);
    let blocks: Vec<Vec<Vec2>> = map
        .cabinets
        .iter()
        .map(|c| c.sides.iter().map(|e| e.a).collect())
        .collect();
    map_walls(map)
        .into_iter()
        .map(|w| {
            let d = w.b - w.a;
            let len = d.norm();
            if len < 1e-9 {
                return MapWall::new(w, None);
            }
            let n = Vec2::new(-d.y / len, d.x / len);
            let mid = (w.a + w.b) * 0.5;
            let free = |s: f64| is_free(mid + n * (0.05 * s), &loops, &blocks);
            let side = match (free(1.0), free(-1.0)) {
                (true, false) => Some(n),
                (false, true) => Some(n * -1.0),
                _ => None,
            };
            MapWall::new(w, side)
        })
        .collect()
}

/// A map wall as the wall fit matches it: the segment, the side it can be
/// seen from, and its length and direction, worked out once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapWall {
    seg: Segment,
    /// The unit normal towards the free side, `None` when both are free.
    side: Option<Vec2>,
    len: f64,
    /// The unit direction from `a` to `b` (zero for a wall too short to have one).
    u: Vec2,
    /// The direction's angle.
    angle: f64,
}

impl MapWall {
    /// The wall `seg`, seen only from the side its unit normal `side`
    /// points to (from both with `None`).
    pub fn new(seg: Segment, side: Option<Vec2>) -> Self {
        let wd = seg.b - seg.a;
        let len = wd.norm();
        let u = if len < 1e-9 {
            Vec2::default()
        } else {
            wd * (1.0 / len)
        };
        Self {
            seg,
            side,
            len,
            u,
            angle: wd.y.atan2(wd.x),
        }
    }
}

/// What a wall fit found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallFit {
    /// The fitted pose.
    pub pose: Pose2,
    /// Seen walls long enough to use.
    pub long: usize,
    /// Of those, how many lie on a map wall at the fitted pose.
    pub matched: usize,
    /// Whether the matched walls fix the position in both directions (not
    /// all parallel).
    pub constrained: bool,
}

/// The map wall `seg` (robot-frame ends `p`, `q`, put into the map by
/// `pose`, whose `frame` it is) lies on, if any: the one with the smallest mean distance. The
/// gates are tested cheapest first; a wall must pass them all.
fn match_wall(
    walls: &[MapWall],
    pose: Pose2,
    frame: &Frame,
    (p, q): (Vec2, Vec2),
) -> Option<Segment> {
    let (a, b) = (frame.to_world(p), frame.to_world(q));
    let d = b - a;
    let seen_angle = d.y.atan2(d.x);
    let mut best: Option<(f64, Segment)> = None;
    for w in walls {
        let s = w.seg;
        // Only a face PICO stands in front of can be seen.
        if w.side.is_some_and(|n| n.dot(&(pose.p - s.a)) < 0.0) || w.len < 1e-9 {
            continue;
        }
        let n = Vec2::new(-w.u.y, w.u.x);
        let (da, db) = (n.dot(&(a - s.a)).abs(), n.dot(&(b - s.a)).abs());
        if da > DIST_GATE_M || db > DIST_GATE_M {
            continue;
        }
        let (ta, tb) = (w.u.dot(&(a - s.a)), w.u.dot(&(b - s.a)));
        let (lo, hi) = (ta.min(tb), ta.max(tb));
        if hi < -OVERLAP_SLACK_M || lo > w.len + OVERLAP_SLACK_M {
            continue;
        }
        // Directions agree modulo π.
        let diff = wrap_angle(2.0 * (seen_angle - w.angle)) / 2.0;
        if diff.abs() > ANGLE_GATE_RAD {
            continue;
        }
        let mean = 0.5 * (da + db);
        if best.is_none_or(|(m, _)| mean < m) {
            best = Some((mean, s));
        }
    }
    best.map(|(_, w)| w)
}

/// Fits `pose` so the seen walls (`seen`, robot frame) lie on the map's
/// `walls`. Directions the matched walls do not constrain stay as they are.
pub fn fit(walls: &[MapWall], seen: &[(Vec2, Vec2)], pose: Pose2) -> WallFit {
    let long: Vec<(Vec2, Vec2)> = seen
        .iter()
        .copied()
        .filter(|(p, q)| p.metric_distance(q) >= MIN_WALL_M)
        .collect();
    let mut at = pose;
    let mut matched = 0;
    let mut constrained = false;
    for _ in 0..3 {
        // Normal equations of the point-to-line residuals in (dx, dy, dyaw).
        let mut h = [[0.0f64; 3]; 3];
        let mut g = [0.0f64; 3];
        matched = 0;
        let frame = at.frame();
        for &(p, q) in &long {
            let Some(w) = match_wall(walls, at, &frame, (p, q)) else {
                continue;
            };
            matched += 1;
            let u = (w.b - w.a) * (1.0 / w.length());
            let n = Vec2::new(-u.y, u.x);
            for local in [p, q] {
                let x = frame.to_world(local);
                let r = at.p - x;
                // d(x)/d(yaw) = perp(x - t).
                let j = [n.x, n.y, n.dot(&Vec2::new(r.y, -r.x))];
                let e = -n.dot(&(x - w.a));
                for i in 0..3 {
                    g[i] += j[i] * e;
                    for k in 0..3 {
                        h[i][k] += j[i] * j[k];
                    }
                }
            }
        }
        if matched == 0 {
            break;
        }
        // How well the position is pinned: the smaller eigenvalue of the
        // position block (2 per wall end for perpendicular walls, ~0 for parallel).
        let (a, b, c) = (h[0][0], h[0][1], h[1][1]);
        let min_eig = 0.5 * (a + c) - (0.25 * (a - c).powi(2) + b * b).sqrt();
        constrained = min_eig > 0.5;
        for (i, row) in h.iter_mut().enumerate() {
            row[i] += 1e-3;
        }
        let Some(d) = solve3(h, g) else { break };
        at = Pose2 {
            p: at.p + Vec2::new(d[0], d[1]),
            yaw: wrap_angle(at.yaw + d[2]),
        };
    }
    WallFit {
        pose: at,
        long: long.len(),
        matched,
        constrained,
    }
}

/// Solves the 3×3 system `h x = g` (Cramer's rule), `None` when singular.
fn solve3(h: [[f64; 3]; 3], g: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(h);
    if d.abs() < 1e-12 {
        return None;
    }
    let mut x = [0.0; 3];
    for (col, xi) in x.iter_mut().enumerate() {
        let mut m = h;
        for row in 0..3 {
            m[row][col] = g[row];
        }
        *xi = det(m) / d;
    }
    Some(x)
}

/// What the laser cannot see through: the map's walls and cabinets, each
/// with its bounding box, so that a ray is tested only against the solids
/// whose box its own box meets.
#[derive(Debug, Clone)]
pub struct Solids {
    segments: Vec<Segment>,
    boxes: Vec<Bounds>,
}

impl Solids {
    /// The walls and cabinet sides of `map`.
    pub fn of(map: &Map) -> Self {
        Self::new(
            map.walls
                .iter()
                .chain(map.cabinets.iter().flat_map(|c| c.sides.iter()))
                .copied()
                .collect(),
        )
    }

    /// These segments.
    pub fn new(segments: Vec<Segment>) -> Self {
        let boxes = segments.iter().map(Bounds::of_segment).collect();
        Self { segments, boxes }
    }

    /// Whether `ray` touches or crosses a solid (the box margin is wider
    /// than the touch tolerance of `Segment::intersects`, so every touch
    /// is kept).
    fn blocks(&self, ray: &Segment) -> bool {
        let reach = Bounds::of_segment(ray);
        self.segments
            .iter()
            .zip(&self.boxes)
            .any(|(w, bx)| bx.meets(&reach, RAY_BOX_SLACK_M) && w.intersects(ray))
    }

    /// The share of the scan's points (robot frame) that, seen from `pose`,
    /// lie beyond a solid: the laser saw through a wall, so the pose is
    /// wrong. What the map does not know (boxes, people, closed doors) only
    /// ever shortens a beam, so from the right pose this is (nearly) none.
    pub fn seen_through(&self, beams: &[Vec2], pose: Pose2) -> f64 {
        share_blocked(beams, pose, |ray| self.blocks(ray))
    }
}

/// A scan's point is pulled back this far before the see-through check: a
/// point on a wall, seen with noise and a pose some centimetres off, is not
/// beyond it, m.
const THROUGH_MARGIN_M: f64 = 0.15;
/// How near a solid's bounding box must come to a ray's for the two to be
/// tested, m (wider than the touch tolerance of `Segment::intersects`).
const RAY_BOX_SLACK_M: f64 = 1e-9;
/// Every this many of a scan's points is checked.
const THROUGH_STEP: usize = 3;

/// The share of the checked rays from `pose` to (just short of) the scan's
/// points that `blocked` says are blocked.
fn share_blocked(beams: &[Vec2], pose: Pose2, blocked: impl Fn(&Segment) -> bool) -> f64 {
    let (mut checked, mut through) = (0usize, 0usize);
    let frame = pose.frame();
    for b in beams.iter().step_by(THROUGH_STEP) {
        let r = b.norm();
        if r <= THROUGH_MARGIN_M {
            continue;
        }
        checked += 1;
        let ray = Segment::new(pose.p, frame.to_world(*b * ((r - THROUGH_MARGIN_M) / r)));
        through += usize::from(blocked(&ray));
    }
    if checked == 0 {
        0.0
    } else {
        through as f64 / checked as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn room() -> Vec<MapWall> {
        room_walls()
            .into_iter()
            .map(|w| MapWall::new(w, None))
            .collect()
    }

    fn room_walls() -> Vec<Segment> {
        let p = |x, y| Vec2::new(x, y);
        vec![
            Segment::new(p(0.0, 0.0), p(4.0, 0.0)),
            Segment::new(p(4.0, 0.0), p(4.0, 3.0)),
            Segment::new(p(4.0, 3.0), p(0.0, 3.0)),
            Segment::new(p(0.0, 3.0), p(0.0, 0.0)),
        ]
    }

    /// The walls of `room` as seen from `truth`, in its frame.
    fn seen_from(truth: Pose2) -> Vec<(Vec2, Vec2)> {
        room_walls()
            .iter()
            .map(|w| (truth.to_local(w.a), truth.to_local(w.b)))
            .collect()
    }

    #[test]
    fn an_offset_pose_is_pulled_onto_the_walls() {
        let truth = Pose2::new(1.5, 1.2, 0.3);
        let guess = Pose2::new(1.56, 1.15, 0.34);
        let f = fit(&room(), &seen_from(truth), guess);
        assert_eq!((f.long, f.matched), (4, 4));
        assert!(f.constrained);
        assert!(f.pose.p.metric_distance(&truth.p) < 1e-6, "{:?}", f.pose);
        assert!(wrap_angle(f.pose.yaw - truth.yaw).abs() < 1e-6);
    }

    #[test]
    fn parallel_walls_fix_heading_and_sideways_only() {
        let truth = Pose2::new(1.5, 1.2, 0.0);
        let guess = Pose2::new(1.6, 1.25, 0.03);
        // Only the two long walls (y = 0 and y = 3), seen as partial stretches.
        let seen: Vec<(Vec2, Vec2)> = [
            (Vec2::new(1.0, 0.0), Vec2::new(2.5, 0.0)),
            (Vec2::new(1.0, 3.0), Vec2::new(2.5, 3.0)),
        ]
        .iter()
        .map(|&(a, b)| (truth.to_local(a), truth.to_local(b)))
        .collect();
        let f = fit(&room(), &seen, guess);
        assert_eq!(f.matched, 2);
        assert!(!f.constrained);
        assert!((f.pose.p.y - truth.p.y).abs() < 1e-3, "{:?}", f.pose);
        assert!(
            (f.pose.p.x - guess.p.x).abs() < 0.01,
            "x stays: {:?}",
            f.pose
        );
        assert!(f.pose.yaw.abs() < 1e-3);
    }

    #[test]
    fn the_far_face_of_a_thick_wall_is_never_matched() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../maps");
        let map = Map::load(&dir.join("hospital-2019.json")).unwrap();
        let walls = map_walls_facing(&map);
        // In the right room facing west, the west wall x = 4.5 is 0.59 m
        // ahead; the hallway's wall x = 4.3 is its other face.
        let truth = Pose2::new(5.09, 2.36, std::f64::consts::PI);
        let seen = [(
            truth.to_local(Vec2::new(4.5, 2.1)),
            truth.to_local(Vec2::new(4.5, 3.9)),
        )];
        // From a guess 0.15 m west of the truth the x = 4.3 face is nearer,
        // but it faces the hallway: the fit goes to x = 4.5.
        let f = fit(&walls, &seen, Pose2::new(4.94, 2.36, std::f64::consts::PI));
        assert_eq!(
            f.matched, 0,
            "4.5 is 0.15 m off the gate, 4.3 faces away: {f:?}"
        );
        let f = fit(&walls, &seen, Pose2::new(5.0, 2.36, std::f64::consts::PI));
        assert_eq!(f.matched, 1);
        assert!((f.pose.p.x - 5.09).abs() < 1e-3, "{f:?}");
    }

    #[test]
    fn walls_far_off_do_not_match() {
        let truth = Pose2::new(1.5, 1.2, 0.0);
        let f = fit(&room(), &seen_from(truth), Pose2::new(1.5, 1.2, 0.6));
        assert_eq!(f.matched, 0);
        assert_eq!(f.pose, Pose2::new(1.5, 1.2, 0.6));
    }

    #[test]
    fn the_see_through_share_is_what_testing_every_solid_gives() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        // Solids on a 5 cm lattice, many axis-aligned, so that rays touch
        // ends and run along walls.
        let mut at = || {
            Vec2::new(
                f64::from(rng.gen_range(0..80)) * 0.05,
                f64::from(rng.gen_range(0..60)) * 0.05,
            )
        };
        let solids: Vec<Segment> = (0..120)
            .map(|i| {
                let a = at();
                let b = at();
                match i % 3 {
                    0 => Segment::new(a, Vec2::new(b.x, a.y)),
                    1 => Segment::new(a, Vec2::new(a.x, b.y)),
                    _ => Segment::new(a, b),
                }
            })
            .collect();
        let every = |beams: &[Vec2], pose: Pose2| {
            share_blocked(beams, pose, |ray| solids.iter().any(|w| w.intersects(ray)))
        };
        let boxed = Solids::new(solids.clone());
        let mut rng = rand::rngs::StdRng::seed_from_u64(4);
        for _ in 0..200 {
            let pose = Pose2::new(
                f64::from(rng.gen_range(0..80)) * 0.05,
                f64::from(rng.gen_range(0..60)) * 0.05,
                f64::from(rng.gen_range(0..8)) * std::f64::consts::FRAC_PI_4,
            );
            let beams: Vec<Vec2> = (0..300)
                .map(|_| {
                    Vec2::new(
                        f64::from(rng.gen_range(-60..60)) * 0.05,
                        f64::from(rng.gen_range(-60..60)) * 0.05,
                    )
                })
                .collect();
            assert_eq!(boxed.seen_through(&beams, pose), every(&beams, pose));
        }
    }
}
