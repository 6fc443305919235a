//! EMC map files: walls, cabinets, doors and the start area.
//!
//! The format (`points` in metres, `walls` as index pairs, `cabinets` as four
//! index pairs each whose first is the front, optional `doors` and
//! `start_area`) is the one the 2019 course used; see `config/README.md`.

use crate::WorldError;
use crate::geometry::{Segment, Vec2, finite_vec, point_in_polygon};
use serde::Deserialize;
use std::path::Path;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPoint {
    x: f64,
    y: f64,
    /// Free text or a number; the EMC files number their points with it.
    #[serde(default, rename = "_comment")]
    _comment: Option<serde_json::Value>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMap {
    #[serde(default, rename = "_comment")]
    _comment: Option<serde_json::Value>,
    points: Vec<RawPoint>,
    walls: Vec<Vec<usize>>,
    #[serde(default)]
    cabinets: Vec<Vec<Vec<usize>>>,
    #[serde(default)]
    doors: Vec<Vec<usize>>,
    #[serde(default)]
    start_area: Vec<Vec<usize>>,
}

/// A cabinet: four sides, the first of which is the front.
#[derive(Debug, Clone, PartialEq)]
pub struct Cabinet {
    /// The four sides; `sides[0]` is the front.
    pub sides: [Segment; 4],
}

impl Cabinet {
    /// The front side.
    pub fn front(&self) -> Segment {
        self.sides[0]
    }

    /// The centre of the cabinet.
    pub fn centre(&self) -> Vec2 {
        let s = self.sides.iter().fold(Vec2::default(), |acc, s| acc + s.a);
        s * 0.25
    }

    /// The unit normal of the front, pointing away from the cabinet.
    pub fn outward(&self) -> Vec2 {
        let f = self.front();
        let d = f.b - f.a;
        let n = Vec2::new(-d.y, d.x) * (1.0 / d.norm());
        let mid = (f.a + f.b) * 0.5;
        if (mid - self.centre()).dot(&n) >= 0.0 {
            n
        } else {
            n * -1.0
        }
    }

    /// The point in the middle of the region of depth `depth_m` in front of
    /// the front side (where the seed places the cabinet's path point).
    pub fn front_point(&self, depth_m: f64) -> Vec2 {
        let f = self.front();
        (f.a + f.b) * 0.5 + self.outward() * (depth_m * 0.5)
    }

    /// The heading a robot must have to face the cabinet from its front region.
    pub fn facing_yaw(&self) -> f64 {
        let n = self.outward() * -1.0;
        n.y.atan2(n.x)
    }
}

/// The farthest a map point may lie from the origin on either axis, m.
pub const MAX_COORD_M: f64 = 1000.0;

/// The most a map's walls may span on either axis, m. Every grid over a
/// map is sized by it: the particle localiser's 2 cm likelihood field (at
/// most 25 M cells, 100 MB), the point-map builder's 5 cm clearance grid.
pub const MAX_SPAN_M: f64 = 100.0;

/// A validated map.
#[derive(Debug, Clone, PartialEq)]
pub struct Map {
    /// The map's points, in file order.
    pub points: Vec<Vec2>,
    /// Walls as segments.
    pub walls: Vec<Segment>,
    /// Cabinets.
    pub cabinets: Vec<Cabinet>,
    /// The segments closed doors occupy (open by default; scenarios close them).
    pub doors: Vec<Segment>,
    /// The start area as a polygon (empty when the map has none).
    pub start_area: Vec<Vec2>,
}

impl Map {
    /// Loads and validates a map file.
    pub fn load(path: &Path) -> Result<Self, WorldError> {
        let text = crate::read_text(path, crate::MAX_INPUT_BYTES)
            .map_err(|e| WorldError::read(path, e))?;
        Self::parse(path, &text)
    }

    /// Parses and validates map JSON read from `path` (named in errors).
    pub fn parse(path: &Path, text: &str) -> Result<Self, WorldError> {
        let raw: RawMap = serde_json::from_str(text).map_err(|e| {
            WorldError::invalid(
                path,
                "",
                format!("{e} (line {}, column {})", e.line(), e.column()),
            )
        })?;
        let bad = |field: String, msg: String| WorldError::invalid(path, &field, msg);
        let mut points = Vec::with_capacity(raw.points.len());
        for (i, p) in raw.points.iter().enumerate() {
            let v = Vec2::new(p.x, p.y);
            if !(finite_vec(v) && v.x.abs() <= MAX_COORD_M && v.y.abs() <= MAX_COORD_M) {
                return Err(bad(
                    format!("points[{i}]"),
                    format!(
                        "({}, {}): expected x and y from -{MAX_COORD_M} to {MAX_COORD_M} m",
                        p.x, p.y
                    ),
                ));
            }
            points.push(v);
        }
        let segment = |field: String, pair: &[usize]| -> Result<Segment, WorldError> {
            let [i, j] = pair else {
                return Err(bad(
                    field,
                    format!(
                        "expected a pair of point indices, found {} values",
                        pair.len()
                    ),
                ));
            };
            let get = |k: usize| {
                points.get(k).copied().ok_or_else(|| {
                    bad(
                        field.clone(),
                        format!(
                            "point index {k} is out of range (the map has {} points)",
                            points.len()
                        ),
                    )
                })
            };
            let (a, b) = (get(*i)?, get(*j)?);
            if a == b {
                return Err(bad(field, "expected two distinct points".into()));
            }
            Ok(Segment::new(a, b))
        };
        if raw.walls.is_empty() {
            return Err(bad("walls".into(), "expected at least one wall".into()));
        }
        let walls = raw
            .walls
            .iter()
            .enumerate()
            .map(|(i, w)| segment(format!("walls[{i}]"), w))
            .collect::<Result<Vec<_>, _>>()?;
        let mut cabinets = Vec::new();
        for (c, sides) in raw.cabinets.iter().enumerate() {
            let field = format!("cabinets[{c}]");
            let [s0, s1, s2, s3] = sides.as_slice() else {
                return Err(bad(
                    field,
                    format!(
                        "expected four segments (front first), found {}",
                        sides.len()
                    ),
                ));
            };
            let sides = [
                segment(format!("{field}[0]"), s0)?,
                segment(format!("{field}[1]"), s1)?,
                segment(format!("{field}[2]"), s2)?,
                segment(format!("{field}[3]"), s3)?,
            ];
            for k in 0..4 {
                if sides[k].b != sides[(k + 1) % 4].a {
                    return Err(bad(
                        field,
                        format!(
                            "side {k} does not end where side {} starts: the four sides must form a closed loop",
                            (k + 1) % 4
                        ),
                    ));
                }
            }
            cabinets.push(Cabinet { sides });
        }
        let doors = raw
            .doors
            .iter()
            .enumerate()
            .map(|(i, d)| segment(format!("doors[{i}]"), d))
            .collect::<Result<Vec<_>, _>>()?;
        let mut start_area = Vec::new();
        for (i, e) in raw.start_area.iter().enumerate() {
            start_area.push(segment(format!("start_area[{i}]"), e)?.a);
        }
        let map = Self {
            points,
            walls,
            cabinets,
            doors,
            start_area,
        };
        let (lo, hi) = map.bounds();
        if hi.x - lo.x > MAX_SPAN_M || hi.y - lo.y > MAX_SPAN_M {
            return Err(bad(
                "walls".into(),
                format!(
                    "they span {:.1} m × {:.1} m: expected at most {MAX_SPAN_M} m each way (what every grid over the map is sized for)",
                    hi.x - lo.x,
                    hi.y - lo.y
                ),
            ));
        }
        if !map.start_area.is_empty() {
            map.check_inside("start_area", &map.start_area.clone())
                .map_err(|m| bad("start_area".into(), m))?;
        }
        Ok(map)
    }

    /// The bounding box of the walls: (min, max).
    pub fn bounds(&self) -> (Vec2, Vec2) {
        let mut lo = Vec2::new(f64::INFINITY, f64::INFINITY);
        let mut hi = Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
        for s in &self.walls {
            for p in [s.a, s.b] {
                lo = Vec2::new(lo.x.min(p.x), lo.y.min(p.y));
                hi = Vec2::new(hi.x.max(p.x), hi.y.max(p.y));
            }
        }
        (lo, hi)
    }

    /// Whether `p` lies inside the walls: rays from it in 36 directions
    /// mostly hit a wall. A point outside a building sees no wall in at least
    /// half of the directions; one inside misses only through doorways and open
    /// corridor ends. (Validation needs no more than this.)
    pub fn encloses(&self, p: Vec2) -> bool {
        let hits = (0..36)
            .filter(|k| {
                let a = *k as f64 * std::f64::consts::TAU / 36.0;
                let d = Vec2::new(a.cos(), a.sin());
                self.walls.iter().any(|w| w.ray_hit(p, d).is_some())
            })
            .count();
        hits >= 24
    }

    /// `Ok` when every vertex of `polygon` lies inside the walls and no wall
    /// crosses it; otherwise a message naming the first offending vertex.
    pub fn check_inside(&self, what: &str, polygon: &[Vec2]) -> Result<(), String> {
        for (i, v) in polygon.iter().enumerate() {
            if !self.encloses(*v) {
                return Err(format!(
                    "{what} vertex {i} ({:.2}, {:.2}) lies outside the walls",
                    v.x, v.y
                ));
            }
        }
        Ok(())
    }

    /// Whether `p` lies in the start area (false when the map has none).
    pub fn in_start_area(&self, p: Vec2) -> bool {
        !self.start_area.is_empty() && point_in_polygon(p, &self.start_area)
    }
}
