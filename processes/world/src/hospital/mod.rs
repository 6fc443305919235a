//! Hospitals drawn from a seed: on a given map and point map, the cabinets
//! to visit and their order, closed doors, static obstacles (boxes and
//! cylinders, on the paths too) and walking people ([`people`]: along
//! PICO's line, across a doorway, or beside an obstacle on PICO's line,
//! through the passage it leaves). Every cabinet drawn stays
//! reachable from the start area for a disk as wide as the narrowest passage
//! the rules leave ([`PASSAGE_M`]); each obstacle either leaves such a passage
//! beside it or is recorded as closing the ways it stands on.

use crate::geometry::{Segment, Vec2, polygon_distance, polygon_edges, rotate};
use crate::grid::Grid;
use crate::scenario::Person;
use crate::{Map, PointMap};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

/// The narrowest passage that counts as a way past an obstacle, m.
pub const PASSAGE_M: f64 = 0.6;
/// Obstacles keep this far from the point map's points (PICO's waypoints).
pub(super) const POINT_CLEARANCE_M: f64 = 0.45;
/// ... from a doorway of the map (an obstacle there is a closed door).
const DOOR_CLEARANCE_M: f64 = 0.4;
/// ... from a cabinet's approach: the strip its front sweeps
/// [`APPROACH_DEPTH_M`] straight out (PICO comes in on its axis, and a box
/// beside a cabinet looks like a corner to the localiser).
const APPROACH_CLEARANCE_M: f64 = 0.3;
/// How far out from a cabinet's front its approach reaches.
const APPROACH_DEPTH_M: f64 = 1.0;
/// ... from the start area.
const START_CLEARANCE_M: f64 = 0.3;
/// ... from a walking person's path (so that nobody walks through a box).
pub(super) const PERSON_CLEARANCE_M: f64 = 0.5;
/// ... from each other.
const OBSTACLE_GAP_M: f64 = 0.1;
/// A way is passable beside an obstacle when its ends connect within this
/// band either side of it.
const BAND_M: f64 = 1.2;
/// Whole worlds drawn for a seed before giving up.
const MAX_ATTEMPTS: u32 = 500;
/// Places tried for one obstacle in one world.
pub(super) const MAX_PLACEMENTS: u32 = 200;

mod people;
pub use people::Walk;

/// The ranges a generated hospital is drawn from (`[generate]` of a
/// hospital scenario; counts are inclusive).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HospitalSpec {
    /// How many static obstacles.
    #[serde(default = "default_obstacles")]
    pub obstacles: [u32; 2],
    /// Obstacle size range: a box's sides, a cylinder's diameter, m.
    #[serde(default = "default_obstacle_size")]
    pub obstacle_size: [f64; 2],
    /// How many of the map's doors are closed.
    #[serde(default = "default_closed_doors")]
    pub closed_doors: [u32; 2],
    /// How many people walk.
    #[serde(default = "default_people")]
    pub people: [u32; 2],
    /// How many cabinets to visit (each once, in a drawn order).
    #[serde(default = "default_cabinets")]
    pub cabinets: [u32; 2],
    /// The ways people may walk ([`Walk`]), each person's drawn from them.
    #[serde(default = "people::all_walks")]
    pub walks: Vec<Walk>,
}

fn default_obstacles() -> [u32; 2] {
    [1, 4]
}
fn default_obstacle_size() -> [f64; 2] {
    [0.2, 0.8]
}
fn default_closed_doors() -> [u32; 2] {
    [0, 2]
}
fn default_people() -> [u32; 2] {
    [0, 2]
}
fn default_cabinets() -> [u32; 2] {
    [2, 4]
}

impl Default for HospitalSpec {
    fn default() -> Self {
        Self {
            obstacles: default_obstacles(),
            obstacle_size: default_obstacle_size(),
            closed_doors: default_closed_doors(),
            people: default_people(),
            cabinets: default_cabinets(),
            walks: people::all_walks(),
        }
    }
}

impl HospitalSpec {
    /// `Ok` when every range is ordered and fits `map`; else which one and why.
    pub fn validate(&self, map: &Map) -> Result<(), String> {
        let counts = [
            ("obstacles", self.obstacles, 0, 8),
            ("closed_doors", self.closed_doors, 0, map.doors.len() as u32),
            ("people", self.people, 0, 4),
            ("cabinets", self.cabinets, 1, map.cabinets.len() as u32),
        ];
        for (name, [lo, hi], min, max) in counts {
            if !(lo <= hi && lo >= min && hi <= max) {
                return Err(format!(
                    "`{name}` = [{lo}, {hi}]: expected an ordered range within [{min}, {max}] (for this map)"
                ));
            }
        }
        if self.walks.is_empty() {
            return Err(
                "`walks` = []: expected one or more of \"along\", \"across\", \"beside\"".into(),
            );
        }
        let [lo, hi] = self.obstacle_size;
        if !(lo.is_finite() && hi.is_finite() && lo <= hi && lo >= 0.1 && hi <= 1.5) {
            return Err(format!(
                "`obstacle_size` = [{lo}, {hi}]: expected an ordered range within [0.1, 1.5] m"
            ));
        }
        Ok(())
    }
}

/// The shape of a drawn obstacle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Shape {
    /// A rectangle, turned by any angle.
    Box,
    /// A circle (drawn as a 16-gon).
    Cylinder,
}

/// One obstacle drawn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DrawnObstacle {
    /// Box or cylinder.
    pub shape: Shape,
    /// Its centre, m.
    pub centre: [f64; 2],
    /// A box's sides, or a cylinder's diameter twice, m.
    pub size: [f64; 2],
    /// Its outline.
    pub polygon: Vec<[f64; 2]>,
    /// The point-map paths `[a, b]` it closes: no passage of
    /// [`PASSAGE_M`] beside it. Empty when it leaves one, or stands off
    /// every path.
    pub closes: Vec<[usize; 2]>,
}

/// One walking person drawn: up and down one path of the point map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DrawnPerson {
    /// The two ends walked between, m.
    pub path: [[f64; 2]; 2],
    /// Walking speed.
    pub speed_mps: f64,
    /// The person's radius.
    pub radius_m: f64,
    /// How they walk.
    #[serde(default)]
    pub walk: Walk,
}

impl DrawnPerson {
    /// The path walked, as a segment.
    pub fn segment(&self) -> Segment {
        let [a, b] = self.path.map(|[x, y]| Vec2::new(x, y));
        Segment::new(a, b)
    }
}

/// What was drawn for a seed (the report's `drawn`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Drawn {
    /// The cabinets to visit, in order.
    pub cabinets: Vec<u32>,
    /// Indices of the map's doors that are closed.
    pub closed_doors: Vec<usize>,
    /// The static obstacles.
    pub obstacles: Vec<DrawnObstacle>,
    /// The walking people.
    pub people: Vec<DrawnPerson>,
}

impl Drawn {
    /// The people as the simulator walks them.
    pub fn persons(&self) -> Vec<Person> {
        self.people
            .iter()
            .map(|p| Person {
                radius_m: p.radius_m,
                speed_mps: p.speed_mps,
                path: p.path.iter().map(|&[x, y]| Vec2::new(x, y)).collect(),
            })
            .collect()
    }
}

/// An obstacle as drawn: its shape, centre, size and outline.
type Obstacle = (Shape, Vec2, [f64; 2], Vec<Vec2>);

fn v(p: Vec2) -> [f64; 2] {
    [p.x, p.y]
}

fn count(rng: &mut impl Rng, [lo, hi]: [u32; 2]) -> usize {
    rng.gen_range(lo..=hi) as usize
}

/// The map's fixed solids: walls and cabinet sides.
fn fixed_solids(map: &Map) -> Vec<Segment> {
    map.walls
        .iter()
        .copied()
        .chain(map.cabinets.iter().flat_map(|c| c.sides))
        .collect()
}

/// Every cabinet's approach: the strip its front sweeps [`APPROACH_DEPTH_M`]
/// straight out.
fn approaches(map: &Map) -> Vec<Vec<Vec2>> {
    map.cabinets
        .iter()
        .map(|c| {
            let (f, n) = (c.front(), c.outward() * APPROACH_DEPTH_M);
            vec![f.a, f.b, f.b + n, f.a + n]
        })
        .collect()
}

/// Draws the hospital of `seed` on `map` and `pm`, with PICO starting in
/// `start_area`; an error says why no world could be drawn.
pub fn generate(
    spec: &HospitalSpec,
    map: &Map,
    pm: &PointMap,
    start_area: &[Vec2],
    seed: u64,
) -> Result<Drawn, String> {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed ^ 0x0405_9174);
    let (lo, hi) = map.bounds();
    let base = Grid::new(lo, hi, &fixed_solids(map));
    let start_cells = base.cells_in(start_area);
    if start_cells.is_empty() {
        return Err("the start area is empty".into());
    }
    // Where an obstacle may stand at all: inside the building, doors open
    // (cells more than half a cell from a wall, so no wall is stepped over).
    let inside = base.reach(start_cells.iter().copied(), 0.04, |_| true);
    for _ in 0..MAX_ATTEMPTS {
        if let Some(d) = attempt(spec, map, pm, start_area, &base, &inside, &mut rng) {
            return Ok(d);
        }
    }
    Err(format!(
        "no world with every cabinet reachable after {MAX_ATTEMPTS} draws: narrow the ranges"
    ))
}

/// The rules every obstacle and every person's path keep to, on one map.
struct Rules<'a> {
    spec: &'a HospitalSpec,
    map: &'a Map,
    pm: &'a PointMap,
    base: &'a Grid,
    inside: &'a [bool],
    solids: Vec<Segment>,
    approaches: Vec<Vec<Vec2>>,
    start_area: &'a [Vec2],
    start_edges: Vec<Segment>,
}

impl Rules<'_> {
    fn near_start(&self, s: &Segment, r: f64) -> bool {
        crate::geometry::point_in_polygon(s.a, self.start_area)
            || self.start_edges.iter().any(|e| e.distance_to(s) < r)
    }

    /// The point-map paths a person may walk along: between two plain
    /// points, in a room or a hallway; not through a doorway (one pacing
    /// through a doorway for ever is a door that never opens), nor in front
    /// of a cabinet (nor would a box stand there).
    fn walkable(&self) -> Vec<Segment> {
        let pm = self.pm;
        pm.paths()
            .into_iter()
            .filter(|&(a, b)| pm.cabinet[a].is_none() && pm.cabinet[b].is_none())
            .map(|(a, b)| Segment::new(pm.points[a], pm.points[b]))
            .filter(|s| s.length() >= 1.0 && self.person_may_walk(s))
            .filter(|s| self.map.doors.iter().all(|d| d.distance_to(s) > 0.5))
            .collect()
    }

    /// Whether a person may walk up and down `s`: clear of the walls and
    /// cabinets, of the start area and of every cabinet's approach.
    fn person_may_walk(&self, s: &Segment) -> bool {
        !self.near_start(s, 0.6)
            && self
                .solids
                .iter()
                .all(|w| w.distance_to(s) >= people::WALL_ROOM_M)
            && self
                .approaches
                .iter()
                .all(|a| polygon_distance(a, s) >= PERSON_CLEARANCE_M)
    }

    /// Whether an obstacle `poly` (centred at `centre`) may stand here: in
    /// the building, clear of the walls, the point map's points, the doors,
    /// the start area and the cabinets' approaches.
    fn obstacle_fits(&self, poly: &[Vec2], centre: Vec2) -> bool {
        poly.iter()
            .all(|&p| self.base.cell(p).is_some_and(|i| self.inside[i]))
            && self.solids.iter().all(|w| polygon_distance(poly, w) > 0.02)
            && self
                .pm
                .points
                .iter()
                .all(|&p| polygon_distance(poly, &Segment::new(p, p)) >= POINT_CLEARANCE_M)
            && self
                .map
                .doors
                .iter()
                .all(|d| polygon_distance(poly, d) >= DOOR_CLEARANCE_M)
            && !self
                .start_edges
                .iter()
                .any(|e| polygon_distance(poly, e) < START_CLEARANCE_M)
            && !crate::geometry::point_in_polygon(centre, self.start_area)
            && self.approaches.iter().all(|a| {
                !crate::geometry::point_in_polygon(centre, a)
                    && polygon_edges(a).all(|e| polygon_distance(poly, &e) >= APPROACH_CLEARANCE_M)
            })
    }

    /// Whether two obstacles stand [`OBSTACLE_GAP_M`] apart.
    fn apart(&self, poly: &[Vec2], other: &Obstacle) -> bool {
        polygon_edges(&other.3).all(|e| polygon_distance(poly, &e) >= OBSTACLE_GAP_M)
    }
}

fn attempt(
    spec: &HospitalSpec,
    map: &Map,
    pm: &PointMap,
    start_area: &[Vec2],
    base: &Grid,
    inside: &[bool],
    rng: &mut rand_pcg::Pcg64,
) -> Option<Drawn> {
    let mut cabinets: Vec<u32> = (0..map.cabinets.len() as u32).collect();
    cabinets.shuffle(rng);
    cabinets.truncate(count(rng, spec.cabinets));

    let mut doors: Vec<usize> = (0..map.doors.len()).collect();
    doors.shuffle(rng);
    doors.truncate(count(rng, spec.closed_doors));
    doors.sort_unstable();
    let closed: Vec<Segment> = doors.iter().map(|&d| map.doors[d]).collect();
    let open: Vec<Segment> = (0..map.doors.len())
        .filter(|d| !doors.contains(d))
        .map(|d| map.doors[d])
        .collect();

    let rules = Rules {
        spec,
        map,
        pm,
        base,
        inside,
        solids: fixed_solids(map),
        approaches: approaches(map),
        start_area,
        start_edges: polygon_edges(start_area).collect(),
    };
    let obstacles = count(rng, spec.obstacles);
    let drawn = people::draw(&rules, &open, obstacles, rng);
    let people = drawn.people;
    let walked: Vec<Segment> = people.iter().map(DrawnPerson::segment).collect();
    let mut polygons: Vec<Obstacle> = drawn.obstacles;
    while polygons.len() < obstacles {
        let placed = (0..MAX_PLACEMENTS).find_map(|_| {
            let o = draw_obstacle(spec, map, rng);
            let ok = rules.obstacle_fits(&o.3, o.1)
                && walked
                    .iter()
                    .all(|s| polygon_distance(&o.3, s) >= PERSON_CLEARANCE_M)
                && polygons.iter().all(|q| rules.apart(&o.3, q));
            ok.then_some(o)
        });
        polygons.push(placed?);
    }

    // Everything that stands, and whether each cabinet can still be reached.
    let mut grid = base.clone();
    for d in &closed {
        grid.add_segment(d, PASSAGE_M);
    }
    for (.., poly) in &polygons {
        grid.add_polygon(poly, PASSAGE_M);
    }
    let radius = passage_radius();
    let reached = grid.reach(grid.cells_in(start_area), radius, |_| true);
    for &c in &cabinets {
        let point = pm.points[pm.cabinet_point(c)?];
        if !grid.cells_around(point, 0.45).iter().any(|&i| reached[i]) {
            return None;
        }
    }

    let ways = pm.paths();
    let obstacles = polygons
        .iter()
        .map(|(shape, centre, size, poly)| {
            let closes = ways
                .iter()
                .filter(|&&(a, b)| {
                    let s = Segment::new(pm.points[a], pm.points[b]);
                    polygon_distance(poly, &s) < PASSAGE_M / 2.0 && !passable(&grid, &s, radius)
                })
                .map(|&(a, b)| [a, b])
                .collect();
            DrawnObstacle {
                shape: *shape,
                centre: v(*centre),
                size: *size,
                polygon: poly.iter().map(|&p| v(p)).collect(),
                closes,
            }
        })
        .collect();
    Some(Drawn {
        cabinets,
        closed_doors: doors,
        obstacles,
        people,
    })
}

/// The disk that stands for PICO on the grid: a way through cells whose
/// centres keep this clearance crosses every gap within half a cell of a
/// centre, so it only passes gaps at least [`PASSAGE_M`] wide.
pub fn passage_radius() -> f64 {
    PASSAGE_M / 2.0 + crate::grid::CELL_M / 2.0
}

/// Whether a disk of `radius` gets from one end of `s` to the other within
/// [`BAND_M`] of it.
fn passable(grid: &Grid, s: &Segment, radius: f64) -> bool {
    let from = grid.cells_around(s.a, 0.3);
    let reached = grid.reach(from, radius, |p| s.distance(p) <= BAND_M);
    grid.cells_around(s.b, 0.3).iter().any(|&i| reached[i])
}

/// A box or a cylinder of the spec's sizes somewhere in the map's bounds.
fn draw_obstacle(
    spec: &HospitalSpec,
    map: &Map,
    rng: &mut rand_pcg::Pcg64,
) -> (Shape, Vec2, [f64; 2], Vec<Vec2>) {
    let (lo, hi) = map.bounds();
    let centre = Vec2::new(rng.gen_range(lo.x..hi.x), rng.gen_range(lo.y..hi.y));
    let [a, b] = spec.obstacle_size;
    let size = |rng: &mut rand_pcg::Pcg64| if b > a { rng.gen_range(a..=b) } else { a };
    if rng.gen_bool(0.5) {
        let (w, l) = (size(rng), size(rng));
        let turn = rng.gen_range(0.0..std::f64::consts::PI);
        let poly = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
            .iter()
            .map(|&(sx, sy)| centre + rotate(Vec2::new(sx * w / 2.0, sy * l / 2.0), turn))
            .collect();
        (Shape::Box, centre, [w, l], poly)
    } else {
        let d = size(rng);
        let poly = (0..16)
            .map(|k| {
                let t = k as f64 * std::f64::consts::TAU / 16.0;
                centre + Vec2::new(t.cos(), t.sin()) * (d / 2.0)
            })
            .collect();
        (Shape::Cylinder, centre, [d, d], poly)
    }
}

#[cfg(test)]
mod tests;
