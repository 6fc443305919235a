//! The people of a drawn hospital, each walking one of three ways
//! ([`Walk`]): up and down PICO's own line, across an open doorway, or
//! through the passage beside an obstacle that stands on PICO's line.

use super::{DrawnPerson, Obstacle, Rules, Shape, count, v};
use crate::geometry::{Segment, Vec2, polygon_distance};
use rand::Rng;
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};

/// How a drawn person walks.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Walk {
    /// Up and down a path of the point map: PICO's own line.
    #[default]
    Along,
    /// Across an open doorway, from one room into the other and back: in
    /// the doorway for a moment each way.
    Across,
    /// Up and down a path of the point map shifted to one side, past an
    /// obstacle that stands on the path: through the passage it leaves.
    Beside,
}

/// Every way a person may walk, the default of `walks`.
pub fn all_walks() -> Vec<Walk> {
    vec![Walk::Along, Walk::Across, Walk::Beside]
}

/// A person walks this far either side of a doorway, m.
const ACROSS_REACH_M: f64 = 1.2;
/// A person's path keeps this far from every wall (their radius and the
/// room they keep), m.
pub(super) const WALL_ROOM_M: f64 = 0.3;
/// A path an obstacle stands on for a person to walk beside is at least
/// this long, m.
const BESIDE_PATH_M: f64 = 1.5;
/// How far a person beside an obstacle walks from its side: the middle of
/// the narrowest passage that counts ([`super::PASSAGE_M`]), m.
const BESIDE_OFFSET_M: f64 = super::PASSAGE_M / 2.0;

/// The people drawn, with the obstacles that stand beside the ones who walk
/// [`Walk::Beside`] (at most `obstacles` of them).
pub(super) struct Drawn {
    pub people: Vec<DrawnPerson>,
    pub obstacles: Vec<Obstacle>,
}

/// Draws `count(spec.people)` people by the rules, each walking one of the
/// spec's `walks` (drawn); one who cannot walk the way drawn walks along a
/// path instead, and one who cannot do that is left out of this world.
pub(super) fn draw(
    rules: &Rules,
    open_doors: &[Segment],
    obstacles: usize,
    rng: &mut rand_pcg::Pcg64,
) -> Drawn {
    let mut walkable = rules.walkable();
    walkable.shuffle(rng);
    let mut out = Drawn {
        people: Vec::new(),
        obstacles: Vec::new(),
    };
    for _ in 0..count(rng, rules.spec.people) {
        let walk = *rules.spec.walks.choose(rng).unwrap_or(&Walk::Along);
        let speed_mps = rng.gen_range(0.2..=0.4);
        let drawn = match walk {
            Walk::Across => across(rules, open_doors, rng).map(|p| (Walk::Across, p, None)),
            Walk::Beside if out.obstacles.len() < obstacles => {
                beside(rules, &mut walkable, &out, rng).map(|(p, o)| (Walk::Beside, p, Some(o)))
            }
            _ => None,
        }
        .or_else(|| walkable.pop().map(|s| (Walk::Along, s, None)));
        let Some((walk, path, obstacle)) = drawn else {
            continue;
        };
        // Nobody walks through another one's obstacle.
        let clear = |o: &Obstacle| polygon_distance(&o.3, &path) >= super::PERSON_CLEARANCE_M;
        if !out.obstacles.iter().all(clear) {
            continue;
        }
        out.people.push(DrawnPerson {
            path: [v(path.a), v(path.b)],
            speed_mps,
            radius_m: 0.2,
            walk,
        });
        out.obstacles.extend(obstacle);
    }
    out
}

/// A way across one of the open doorways, through its middle and square to
/// it, [`ACROSS_REACH_M`] into each room (less where a wall is nearer).
fn across(rules: &Rules, open_doors: &[Segment], rng: &mut rand_pcg::Pcg64) -> Option<Segment> {
    let door = open_doors.choose(rng)?;
    let mid = (door.a + door.b) * 0.5;
    let along = (door.b - door.a).normalize();
    let n = Vec2::new(-along.y, along.x);
    [ACROSS_REACH_M, 0.9, 0.6].into_iter().find_map(|reach| {
        let s = Segment::new(mid - n * reach, mid + n * reach);
        (rules.map.encloses(s.a) && rules.map.encloses(s.b) && rules.person_may_walk(&s))
            .then_some(s)
    })
}

/// An obstacle on one of the walkable paths, square to it, and the way
/// beside it, [`BESIDE_OFFSET_M`] from its side, that a person walks.
fn beside(
    rules: &Rules,
    walkable: &mut Vec<Segment>,
    drawn: &Drawn,
    rng: &mut rand_pcg::Pcg64,
) -> Option<(Segment, Obstacle)> {
    let k = walkable.iter().position(|s| s.length() >= BESIDE_PATH_M)?;
    let s = walkable[k];
    let u = (s.b - s.a) / s.length();
    let n = Vec2::new(-u.y, u.x);
    let [lo, hi] = rules.spec.obstacle_size;
    for _ in 0..super::MAX_PLACEMENTS {
        let t = rng.gen_range(0.4..=0.6);
        let centre = s.a + (s.b - s.a) * t;
        // Along the path it keeps clear of the path's points.
        let room = (t.min(1.0 - t) * s.length() - super::POINT_CLEARANCE_M) * 2.0;
        if room < lo {
            break;
        }
        let length = rng.gen_range(lo..=hi.min(room));
        let width = rng.gen_range(lo..=hi);
        let poly: Vec<Vec2> = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
            .iter()
            .map(|&(a, b)| centre + u * (a * length / 2.0) + n * (b * width / 2.0))
            .collect();
        let side = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
        let shift = n * (side * (width / 2.0 + BESIDE_OFFSET_M));
        let path = Segment::new(s.a + shift, s.b + shift);
        let others_clear = drawn
            .people
            .iter()
            .all(|p| polygon_distance(&poly, &p.segment()) >= super::PERSON_CLEARANCE_M);
        if rules.obstacle_fits(&poly, centre)
            && rules.person_may_walk(&path)
            && rules.map.doors.iter().all(|d| d.distance_to(&path) > 0.5)
            && others_clear
            && drawn.obstacles.iter().all(|o| rules.apart(&poly, o))
        {
            walkable.remove(k);
            return Some((path, (Shape::Box, centre, [length, width], poly)));
        }
    }
    None
}
