//! A way round what blocks a leg, planned on what the laser sees and the map
//! knows: two points beside the obstruction, on the side where PICO's
//! footprint clears every point seen and every wall by a margin.

use pico_world::{Segment, Vec2};

/// How far past the front of what blocks the way the second detour point
/// lies: the deepest static obstacle the rules allow (0.8 m) and a margin.
const PAST_M: f64 = 1.0;
/// A point less than this beyond the front of what blocks the way to it is
/// taken (by the obstruction, or too close behind it to reach round it).
const NEAR_M: f64 = 0.3;
/// The sideways offsets tried, nearest first, m.
const OFFSETS_M: [f64; 5] = [0.35, 0.45, 0.55, 0.7, 0.85];
/// Samples along a candidate path, every this many metres.
const STEP_M: f64 = 0.05;

/// Two points that take PICO from `here` round an obstruction `along` metres
/// ahead on the straight way to `goal`, back beside the way past it; `None`
/// when no side leaves a passage. A path is clear when every sample of it is
/// at least `half_width` from every point `seen` and every wall.
pub fn plan(
    here: Vec2,
    goal: Vec2,
    along: f64,
    seen: &[Vec2],
    walls: &[Segment],
    half_width: f64,
) -> Option<[Vec2; 2]> {
    let to_goal = goal - here;
    let dist = to_goal.norm();
    // The point itself at the obstruction, or just behind its front.
    if along + NEAR_M > dist {
        return None;
    }
    let u = to_goal / dist;
    let left = Vec2::new(-u.y, u.x);
    let clear = |a: Vec2, b: Vec2, skip_m: f64| {
        let len = a.metric_distance(&b);
        let n = (len / STEP_M).ceil().max(1.0) as usize;
        (0..=n).all(|k| {
            let t = k as f64 / n as f64;
            if t * len < skip_m {
                return true;
            }
            let p = a + (b - a) * t;
            seen.iter().all(|s| s.metric_distance(&p) >= half_width)
                && walls.iter().all(|w| w.distance(p) >= half_width)
        })
    };
    let mut best: Option<(f64, [Vec2; 2])> = None;
    for side in [1.0, -1.0] {
        for off in OFFSETS_M {
            // Beside the front, beside the back (or the point, if that comes
            // first), then back on the way (or at the point).
            let beside = here + u * (along - 0.1).max(0.0) + left * (side * off);
            let past = here + u * (along + PAST_M).min(dist) + left * (side * off);
            let back = here + u * (along + PAST_M + 0.4).min(dist);
            // The robot's own footprint is where the path starts: skip it.
            if clear(here, beside, 0.15) && clear(beside, past, 0.0) && clear(past, back, 0.0) {
                let cost = here.metric_distance(&beside) + PAST_M + past.metric_distance(&back);
                if best.is_none_or(|(c, _)| cost < c) {
                    best = Some((cost, [beside, past]));
                }
                break;
            }
        }
    }
    best.map(|(_, pts)| pts)
}

/// Whether the points `seen` lie along most (70 %) of `door`: every 5 cm of
/// it, a point within 8 cm — a closed door, not a person or a box in the
/// doorway.
pub fn spans(door: &Segment, seen: &[Vec2]) -> bool {
    let n = (door.length() / STEP_M).ceil().max(1.0) as usize;
    let covered = (0..=n)
        .filter(|&k| {
            let p = door.a + (door.b - door.a) * (k as f64 / n as f64);
            seen.iter().any(|s| s.metric_distance(&p) < 0.08)
        })
        .count();
    covered as f64 >= 0.7 * (n + 1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The outline of a box (centre, half sizes) as points 2 cm apart, the
    /// side facing `from` only (what a laser sees of it).
    fn box_seen(c: Vec2, hx: f64, hy: f64) -> Vec<Vec2> {
        let mut v = Vec::new();
        let n = (2.0 * hy / 0.02) as usize;
        for k in 0..=n {
            v.push(Vec2::new(c.x - hx, c.y - hy + k as f64 * 0.02));
        }
        v
    }

    fn hallway(width: f64) -> Vec<Segment> {
        vec![
            Segment::new(Vec2::new(-1.0, width / 2.0), Vec2::new(10.0, width / 2.0)),
            Segment::new(Vec2::new(-1.0, -width / 2.0), Vec2::new(10.0, -width / 2.0)),
        ]
    }

    #[test]
    fn a_box_on_the_way_with_room_beside_it_is_gone_round_on_that_side() {
        // A 1.6 m hallway, a 0.5 m box on its axis 1.2 m ahead, nudged left:
        // the room is on the right.
        let seen = box_seen(Vec2::new(1.45, 0.1), 0.25, 0.25);
        let [beside, past] = plan(
            Vec2::new(0.0, 0.0),
            Vec2::new(6.0, 0.0),
            1.2,
            &seen,
            &hallway(1.6),
            0.27,
        )
        .expect("a way round");
        assert!(beside.y < -0.3 && past.y < -0.3, "{beside:?} {past:?}");
        assert!(past.x > 1.7 + 0.25, "past the box: {past:?}");
    }

    #[test]
    fn a_door_is_closed_when_the_laser_sees_most_of_it_not_a_person_in_it() {
        let door = Segment::new(Vec2::new(0.8, 2.1), Vec2::new(1.7, 2.1));
        let panel: Vec<Vec2> = (0..=30)
            .map(|k| Vec2::new(0.8 + k as f64 * 0.03, 2.12))
            .collect();
        assert!(spans(&door, &panel));
        // A person (0.4 m) standing in the doorway covers under half of it.
        let person: Vec<Vec2> = (0..=13)
            .map(|k| Vec2::new(1.05 + k as f64 * 0.03, 2.1))
            .collect();
        assert!(!spans(&door, &person));
    }

    #[test]
    fn no_passage_beside_it_means_no_detour() {
        // A 0.9 m hallway with a 0.5 m box in its middle: 0.2 m each side.
        let seen = box_seen(Vec2::new(1.45, 0.0), 0.25, 0.25);
        let none = plan(
            Vec2::new(0.0, 0.0),
            Vec2::new(6.0, 0.0),
            1.2,
            &seen,
            &hallway(0.9),
            0.27,
        );
        assert_eq!(none, None);
        // A wall seen across the whole way (a closed door): none either.
        let door: Vec<Vec2> = (0..=80)
            .map(|k| Vec2::new(1.2, -0.8 + k as f64 * 0.02))
            .collect();
        assert_eq!(
            plan(
                Vec2::new(0.0, 0.0),
                Vec2::new(6.0, 0.0),
                1.2,
                &door,
                &hallway(1.6),
                0.27
            ),
            None
        );
    }

    #[test]
    fn a_point_just_behind_the_front_is_not_gone_round_and_one_past_it_is_reached_beside() {
        let seen = box_seen(Vec2::new(1.45, 0.0), 0.25, 0.25);
        let walls = hallway(3.0);
        let here = Vec2::new(0.0, 0.0);
        assert_eq!(
            plan(here, Vec2::new(1.4, 0.0), 1.2, &seen, &walls, 0.27),
            None
        );
        // A point 0.45 m behind the box, nearer than a whole detour: PICO
        // goes beside the box and comes to the point from the side.
        let [beside, past] =
            plan(here, Vec2::new(2.15, 0.0), 1.2, &seen, &walls, 0.27).expect("a way round");
        assert!(beside.y.abs() > 0.3, "{beside:?}");
        assert!(
            (past.x - 2.15).abs() < 1e-9 && past.y.abs() > 0.3,
            "{past:?}"
        );
    }
}
