//! A way round what blocks a leg, planned on what the laser sees and the map
//! knows: the shortest way on a 5 cm clearance grid ([`pico_world::grid`])
//! round every point seen and every wall, by PICO's half width and a margin,
//! cut down to the few straight stretches it is made of.

use pico_world::grid::Grid;
use pico_world::{Segment, Vec2};

/// The grid reaches this far beyond PICO and the leg's point, m.
const MARGIN_M: f64 = 1.5;
/// Cells within this of PICO count as free: its own place (what it stands
/// beside is what made it stop).
const OWN_M: f64 = 0.2;
/// A way round longer than the straight way by more than this is no
/// detour: the route's other ways are the planner's business.
const LONGEST_EXTRA_M: f64 = 6.0;
/// Samples along the door when telling a closed door, every this many metres.
const STEP_M: f64 = 0.05;

/// The points that take PICO from `here` round what blocks the straight way
/// to `goal` (the goal itself not included); `None` when no way keeps
/// `half_width` from every point `seen` and every wall, or the way there is
/// straight (nothing to go round).
pub fn plan(
    here: Vec2,
    goal: Vec2,
    seen: &[Vec2],
    walls: &[Segment],
    half_width: f64,
) -> Option<Vec<Vec2>> {
    let lo = Vec2::new(here.x.min(goal.x), here.y.min(goal.y)) - Vec2::new(MARGIN_M, MARGIN_M);
    let hi = Vec2::new(here.x.max(goal.x), here.y.max(goal.y)) + Vec2::new(MARGIN_M, MARGIN_M);
    let mut grid = Grid::new(lo, hi, &[]);
    let reach = half_width + 0.1;
    for w in walls {
        grid.add_segment(w, reach);
    }
    for p in seen {
        grid.add_point(*p, reach);
    }
    let way = grid.path(here, goal, half_width, OWN_M)?;
    let length: f64 = way.windows(2).map(|w| w[0].metric_distance(&w[1])).sum();
    if length > here.metric_distance(&goal) + LONGEST_EXTRA_M {
        return None;
    }
    // The farthest cell still in a clear straight line, again and again. The
    // first stretch starts in PICO's own place, so it is checked from the
    // first cell outside it.
    let mut points = Vec::new();
    let mut at = 0;
    while at + 1 < way.len() {
        let from = if at == 0 {
            way.iter()
                .position(|p| p.metric_distance(&here) > OWN_M)
                .map_or(way[0], |k| way[k])
        } else {
            way[at]
        };
        let next = (at + 1..way.len())
            .rev()
            .find(|&k| grid.clear_line(from, way[k], half_width))
            .unwrap_or(at + 1);
        points.push(way[next]);
        at = next;
    }
    // The last point is the goal itself (a cell centre near it).
    points.pop();
    (!points.is_empty()).then_some(points)
}

/// Whether the points `seen` lie along most (80 %) of `door`'s inner part
/// (less 0.1 m at each jamb): every 5 cm of it, a point within 4 cm — a
/// closed door, flat in the doorway, not a person or a box in it.
pub fn spans(door: &Segment, seen: &[Vec2]) -> bool {
    let len = door.length();
    if len <= 0.3 {
        return false;
    }
    let u = (door.b - door.a) / len;
    let (a, b) = (door.a + u * 0.1, door.b - u * 0.1);
    let n = ((len - 0.2) / STEP_M).ceil().max(1.0) as usize;
    let covered = (0..=n)
        .filter(|&k| {
            let p = a + (b - a) * (k as f64 / n as f64);
            seen.iter().any(|s| s.metric_distance(&p) < 0.04)
        })
        .count();
    covered as f64 >= 0.8 * (n + 1) as f64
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
        let way = plan(
            Vec2::new(0.0, 0.0),
            Vec2::new(6.0, 0.0),
            &seen,
            &hallway(1.6),
            0.27,
        )
        .expect("a way round");
        // Every stretch keeps PICO's half width from the box and the walls.
        let mut pts = vec![Vec2::new(0.0, 0.0)];
        pts.extend(&way);
        pts.push(Vec2::new(6.0, 0.0));
        for w in pts.windows(2) {
            for k in 0..=20 {
                let p = w[0] + (w[1] - w[0]) * (k as f64 / 20.0);
                if p.norm() < 0.2 {
                    continue;
                }
                assert!(seen.iter().all(|s| s.metric_distance(&p) >= 0.26), "{p:?}");
                assert!(p.y.abs() <= 0.8 - 0.26, "{p:?}");
            }
        }
        assert!(way.iter().any(|p| p.y < -0.3), "on the right: {way:?}");
        assert!(way.len() <= 3, "a few stretches: {way:?}");
    }

    #[test]
    fn a_way_round_just_past_a_doorway_starts_through_the_doorway() {
        // PICO in a 0.8 m doorway (jambs 0.2 m deep along x = 0..0.2), a
        // 0.3 m cylinder 0.6 m past it, 0.15 m left of the line: the way goes
        // straight through the doorway first, then to the right.
        let walls = vec![
            Segment::new(Vec2::new(0.0, 0.4), Vec2::new(0.2, 0.4)),
            Segment::new(Vec2::new(0.0, -0.4), Vec2::new(0.2, -0.4)),
            Segment::new(Vec2::new(0.2, 0.4), Vec2::new(0.2, 3.0)),
            Segment::new(Vec2::new(0.2, -0.4), Vec2::new(0.2, -3.0)),
            Segment::new(Vec2::new(0.0, 0.4), Vec2::new(0.0, 3.0)),
            Segment::new(Vec2::new(0.0, -0.4), Vec2::new(0.0, -3.0)),
        ];
        let centre = Vec2::new(0.85, 0.15);
        let seen: Vec<Vec2> = (0..24)
            .map(|k| {
                let t = k as f64 * std::f64::consts::TAU / 24.0;
                centre + Vec2::new(t.cos(), t.sin()) * 0.15
            })
            .collect();
        let way = plan(
            Vec2::new(0.1, 0.0),
            Vec2::new(2.0, 0.0),
            &seen,
            &walls,
            0.27,
        )
        .expect("a way round");
        assert!(way.iter().any(|p| p.y < -0.2), "{way:?}");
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
        // Nor does the half of a person's circle the laser sees, centred in
        // the doorway, with the jambs beside it.
        let mut arc: Vec<Vec2> = (0..=20)
            .map(|k| {
                let t = std::f64::consts::PI * (1.0 + k as f64 / 20.0);
                Vec2::new(1.25, 2.1) + Vec2::new(t.cos(), t.sin()) * 0.2
            })
            .collect();
        arc.extend((0..=10).map(|k| Vec2::new(0.8, 2.0 + k as f64 * 0.02)));
        arc.extend((0..=10).map(|k| Vec2::new(1.7, 2.0 + k as f64 * 0.02)));
        assert!(!spans(&door, &arc));
    }

    #[test]
    fn no_passage_beside_it_means_no_detour() {
        // A 0.9 m hallway with a 0.5 m box in its middle: 0.2 m each side.
        let seen = box_seen(Vec2::new(1.45, 0.0), 0.25, 0.25);
        let none = plan(
            Vec2::new(0.0, 0.0),
            Vec2::new(6.0, 0.0),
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
                &door,
                &hallway(1.6),
                0.27
            ),
            None
        );
    }

    #[test]
    fn a_point_inside_what_blocks_the_way_has_no_way_to_it() {
        let seen = box_seen(Vec2::new(1.45, 0.0), 0.25, 0.25);
        let walls = hallway(3.0);
        let here = Vec2::new(0.0, 0.0);
        assert_eq!(plan(here, Vec2::new(1.3, 0.0), &seen, &walls, 0.27), None);
        // A point 0.45 m behind the box's seen front is reached round it.
        let way = plan(here, Vec2::new(1.65, 0.0), &seen, &walls, 0.27).expect("a way round");
        assert!(way.iter().any(|p| p.y.abs() > 0.3), "{way:?}");
    }
}
