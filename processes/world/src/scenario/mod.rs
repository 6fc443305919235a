//! Scenario files (TOML): which challenge, which map, where PICO starts, doors,
//! obstacles, people, the finish line, noise, time limit and seed.
//!
//! Paths inside a scenario are relative to the scenario file. Every key is
//! documented in `config/README.md`.

mod checks;

use crate::geometry::{Segment, Vec2};
use crate::hospital::{Drawn, HospitalSpec};
use crate::{Map, NoiseModel, PointMap, WorldError, escape};
pub(crate) use checks::in_range;
use checks::{check_name, finite, noise, points, simple_polygon};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Which challenge a scenario poses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Challenge {
    /// Escape a room never seen before.
    Escape,
    /// Visit cabinets in order in the hospital.
    Hospital,
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum RawYaw {
    Fixed(f64),
    Word(String),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStart {
    x: Option<f64>,
    y: Option<f64>,
    yaw: Option<RawYaw>,
    area: Option<Vec<[f64; 2]>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDoor {
    index: usize,
    closed: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObstacle {
    polygon: Vec<[f64; 2]>,
    #[serde(default)]
    jitter: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPerson {
    radius: f64,
    speed: f64,
    path: Vec<[f64; 2]>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMover {
    size: [f64; 2],
    speed_mps: f64,
    trigger_radius_m: f64,
    #[serde(default)]
    repeat: bool,
    path: Vec<[f64; 2]>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFinish {
    segment: [[f64; 2]; 2],
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: String,
    challenge: Challenge,
    map: Option<String>,
    generate: Option<toml::Value>,
    pointmap: Option<String>,
    #[serde(default)]
    cabinets: Vec<u32>,
    time_limit_s: Option<f64>,
    #[serde(default = "default_seed")]
    seed: u64,
    start: Option<RawStart>,
    #[serde(default)]
    doors: Vec<RawDoor>,
    #[serde(default)]
    obstacles: Vec<RawObstacle>,
    #[serde(default)]
    people: Vec<RawPerson>,
    #[serde(default)]
    movers: Vec<RawMover>,
    finish: Option<RawFinish>,
    noise: Option<toml::Table>,
}

fn default_seed() -> u64 {
    1
}

/// The heading PICO starts with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Yaw {
    /// A known heading.
    Fixed(f64),
    /// Drawn uniformly from the seed (the 2019 robot started with unknown orientation).
    Random,
}

/// Where PICO starts.
#[derive(Debug, Clone, PartialEq)]
pub enum Start {
    /// At a point.
    At {
        /// Position.
        p: Vec2,
        /// Heading.
        yaw: Yaw,
    },
    /// Anywhere in a polygon (drawn from the seed).
    Area {
        /// The polygon.
        polygon: Vec<Vec2>,
        /// Heading.
        yaw: Yaw,
    },
}

/// A static obstacle not on the map.
#[derive(Debug, Clone, PartialEq)]
pub struct Obstacle {
    /// Its outline.
    pub polygon: Vec<Vec2>,
    /// Each run shifts it by up to this much in x and y (drawn from the seed).
    pub jitter_m: f64,
}

/// A person walking a looped path.
#[derive(Debug, Clone, PartialEq)]
pub struct Person {
    /// Radius of the circle the person occupies.
    pub radius_m: f64,
    /// Walking speed.
    pub speed_mps: f64,
    /// The looped path (one point = standing still).
    pub path: Vec<Vec2>,
}

/// A box that stands still until PICO comes within its trigger radius, then
/// moves along its path once, or back and forth (the EMC simulator's moving
/// objects).
#[derive(Debug, Clone, PartialEq)]
pub struct Mover {
    /// Its length, along the way it moves, m.
    pub length_m: f64,
    /// Its width, m.
    pub width_m: f64,
    /// Its speed once woken.
    pub speed_mps: f64,
    /// PICO's centre this near the box's centre wakes it.
    pub trigger_radius_m: f64,
    /// Back and forth for ever, rather than once.
    pub repeat: bool,
    /// The way it moves, from where it stands.
    pub path: Vec<Vec2>,
}

/// A validated scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The scenario file.
    pub path: PathBuf,
    /// Its name.
    pub name: String,
    /// The challenge.
    pub challenge: Challenge,
    /// The map (loaded, or generated from the seed).
    pub map: Map,
    /// The map file (`None` for a generated room).
    pub map_path: Option<PathBuf>,
    /// The point map file, for the hospital.
    pub pointmap: Option<PathBuf>,
    /// The point map built from the map, for a hospital scenario that names
    /// none (`pico run` writes it beside the report for the planner and
    /// the mission).
    pub built_pointmap: Option<PointMap>,
    /// Cabinets to visit, in order.
    pub cabinets: Vec<u32>,
    /// Time limit, sim seconds.
    pub time_limit_s: f64,
    /// The seed every random draw of a run derives from.
    pub seed: u64,
    /// Where PICO starts.
    pub start: Start,
    /// Indices into `map.doors` of the doors that are closed.
    pub closed_doors: Vec<usize>,
    /// Static obstacles.
    pub obstacles: Vec<Obstacle>,
    /// Walking people.
    pub people: Vec<Person>,
    /// Boxes that wake when PICO comes near.
    pub movers: Vec<Mover>,
    /// The finish line (escape).
    pub finish: Option<Segment>,
    /// Noise.
    pub noise: NoiseModel,
    /// What `[generate]` drew for a hospital (its cabinets, closed doors,
    /// obstacles and people are the ones above).
    pub drawn: Option<Drawn>,
}

impl Scenario {
    /// Loads and validates a scenario; `seed` overrides the file's seed.
    pub fn load(path: &Path, seed: Option<u64>) -> Result<Self, WorldError> {
        Self::load_with_pointmap(path, seed, None)
    }

    /// Loads and validates a scenario with `pointmap` in place of its own
    /// point map (`pico run --pointmap`).
    pub fn load_with_pointmap(
        path: &Path,
        seed: Option<u64>,
        pointmap: Option<&Path>,
    ) -> Result<Self, WorldError> {
        let text = crate::read_text(path, crate::MAX_INPUT_BYTES)
            .map_err(|e| WorldError::read(path, e))?;
        Self::parse_with_pointmap(path, &text, seed, pointmap)
    }

    /// Parses and validates scenario TOML read from `path`.
    pub fn parse(path: &Path, text: &str, seed: Option<u64>) -> Result<Self, WorldError> {
        Self::parse_with_pointmap(path, text, seed, None)
    }

    /// Parses and validates scenario TOML, with `pointmap` (when given) in
    /// place of the scenario's own point map. A hospital scenario without
    /// one gets one built from its map ([`crate::pointmap::build`]).
    pub fn parse_with_pointmap(
        path: &Path,
        text: &str,
        seed: Option<u64>,
        pointmap: Option<&Path>,
    ) -> Result<Self, WorldError> {
        let raw: RawScenario = toml::from_str(text)
            .map_err(|e| WorldError::invalid(path, "", e.to_string().trim_end().to_owned()))?;
        check_name(path, &raw.name)?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let seed = seed.unwrap_or(raw.seed);
        let noise = noise(path, raw.noise)?;

        let bad_generate =
            |e: toml::de::Error| WorldError::invalid(path, "generate", e.to_string().trim_end());
        let mut hospital_spec = None;
        let (map, generated) = match (&raw.map, raw.generate.clone(), raw.challenge) {
            (Some(m), None, _) => (Map::load(&dir.join(m))?, None),
            (None, Some(g), Challenge::Escape) => {
                let spec: escape::RoomSpec = g.try_into().map_err(bad_generate)?;
                spec.validate()
                    .map_err(|m| WorldError::invalid(path, "generate", m))?;
                let room = escape::generate(&spec, seed);
                (room.map.clone(), Some(room))
            }
            (Some(m), Some(g), Challenge::Hospital) => {
                let map = Map::load(&dir.join(m))?;
                let spec: HospitalSpec = g.try_into().map_err(bad_generate)?;
                spec.validate(&map)
                    .map_err(|m| WorldError::invalid(path, "generate", m))?;
                hospital_spec = Some(spec);
                (map, None)
            }
            (None, Some(_), Challenge::Hospital) => {
                return Err(WorldError::invalid(
                    path,
                    "map",
                    "missing: a generated hospital is drawn on a map: give `map` and `pointmap`",
                ));
            }
            (Some(_), Some(_), Challenge::Escape) => {
                return Err(WorldError::invalid(
                    path,
                    "map",
                    "give either `map` or `[generate]`, not both",
                ));
            }
            (None, None, _) => {
                return Err(WorldError::invalid(
                    path,
                    "map",
                    "missing: expected a map file path (or a `[generate]` table for an escape room)",
                ));
            }
        };

        let time_limit_s = match raw.time_limit_s {
            Some(t) => in_range(path, "time_limit_s", t, 1.0, 86_400.0, " s")?,
            None => match raw.challenge {
                Challenge::Escape => 300.0,
                Challenge::Hospital => 900.0,
            },
        };

        for (i, c) in raw.cabinets.iter().enumerate() {
            if *c as usize >= map.cabinets.len() {
                return Err(WorldError::invalid(
                    path,
                    &format!("cabinets[{i}]"),
                    format!(
                        "cabinet {c} does not exist: the map has cabinets 0..{}",
                        map.cabinets.len()
                    ),
                ));
            }
        }
        if raw.challenge == Challenge::Hospital
            && raw.cabinets.is_empty()
            && hospital_spec.is_none()
        {
            return Err(WorldError::invalid(
                path,
                "cabinets",
                "a hospital scenario needs at least one cabinet to visit",
            ));
        }

        let parse_yaw = |y: Option<RawYaw>| -> Result<Yaw, WorldError> {
            match y {
                None => Ok(Yaw::Random),
                Some(RawYaw::Fixed(v)) => Ok(Yaw::Fixed(finite(
                    path,
                    "start.yaw",
                    v,
                    "a finite heading in radians or \"random\"",
                    true,
                )?)),
                Some(RawYaw::Word(w)) if w == "random" => Ok(Yaw::Random),
                Some(RawYaw::Word(w)) => Err(WorldError::invalid(
                    path,
                    "start.yaw",
                    format!("expected a number or \"random\", found \"{w}\""),
                )),
            }
        };
        let start = match (raw.start, &generated) {
            (
                Some(RawStart {
                    x: Some(x),
                    y: Some(y),
                    yaw,
                    area: None,
                }),
                _,
            ) => {
                let p = Vec2::new(
                    finite(path, "start.x", x, "a finite x", true)?,
                    finite(path, "start.y", y, "a finite y", true)?,
                );
                if !map.encloses(p) {
                    return Err(WorldError::invalid(
                        path,
                        "start",
                        format!("({x:.2}, {y:.2}) lies outside the walls"),
                    ));
                }
                Start::At {
                    p,
                    yaw: parse_yaw(yaw)?,
                }
            }
            (
                Some(RawStart {
                    x: None,
                    y: None,
                    yaw,
                    area: Some(area),
                }),
                _,
            ) => {
                let polygon = points(path, "start.area", &area, 3)?;
                simple_polygon(path, "start.area", &polygon)?;
                map.check_inside("start.area", &polygon)
                    .map_err(|m| WorldError::invalid(path, "start.area", m))?;
                Start::Area {
                    polygon,
                    yaw: parse_yaw(yaw)?,
                }
            }
            (
                Some(RawStart {
                    x: None,
                    y: None,
                    yaw,
                    area: None,
                }),
                _,
            ) if !map.start_area.is_empty() => Start::Area {
                polygon: map.start_area.clone(),
                yaw: parse_yaw(yaw)?,
            },
            (None, Some(room)) => Start::Area {
                polygon: room.start_area.clone(),
                yaw: Yaw::Random,
            },
            (None, None) if !map.start_area.is_empty() => Start::Area {
                polygon: map.start_area.clone(),
                yaw: Yaw::Random,
            },
            (
                Some(RawStart {
                    x: None,
                    y: None,
                    yaw,
                    area: None,
                }),
                Some(room),
            ) => Start::Area {
                polygon: room.start_area.clone(),
                yaw: parse_yaw(yaw)?,
            },
            _ => {
                return Err(WorldError::invalid(
                    path,
                    "start",
                    "expected `x` and `y`, or `area = [[x, y], ...]`, or a map with a start area",
                ));
            }
        };

        let mut closed_doors = Vec::new();
        for (i, d) in raw.doors.iter().enumerate() {
            if d.index >= map.doors.len() {
                return Err(WorldError::invalid(
                    path,
                    &format!("doors[{i}].index"),
                    format!(
                        "door {} does not exist: the map has doors 0..{}",
                        d.index,
                        map.doors.len()
                    ),
                ));
            }
            if d.closed {
                closed_doors.push(d.index);
            }
        }

        let mut obstacles = Vec::new();
        for (i, o) in raw.obstacles.iter().enumerate() {
            let field = format!("obstacles[{i}]");
            let polygon = points(path, &format!("{field}.polygon"), &o.polygon, 3)?;
            simple_polygon(path, &format!("{field}.polygon"), &polygon)?;
            map.check_inside(&field, &polygon)
                .map_err(|m| WorldError::invalid(path, &field, m))?;
            let jitter_m = in_range(path, &format!("{field}.jitter"), o.jitter, 0.0, 1.0, " m")?;
            obstacles.push(Obstacle { polygon, jitter_m });
        }

        let mut people = Vec::new();
        for (i, p) in raw.people.iter().enumerate() {
            let field = format!("people[{i}]");
            let radius_m = in_range(path, &format!("{field}.radius"), p.radius, 0.05, 1.0, " m")?;
            let speed_mps = in_range(path, &format!("{field}.speed"), p.speed, 0.0, 3.0, " m/s")?;
            let path_pts = points(path, &format!("{field}.path"), &p.path, 2)?;
            let length: f64 = path_pts
                .windows(2)
                .map(|w| w[0].metric_distance(&w[1]))
                .sum();
            if length < 0.1 {
                return Err(WorldError::invalid(
                    path,
                    &format!("{field}.path"),
                    format!(
                        "the path is {length:.2} m long: expected at least 0.1 m (a person who stands still is an obstacle)"
                    ),
                ));
            }
            people.push(Person {
                radius_m,
                speed_mps,
                path: path_pts,
            });
        }

        let mut movers = Vec::new();
        for (i, m) in raw.movers.iter().enumerate() {
            let field = format!("movers[{i}]");
            let size = |k: usize| {
                in_range(
                    path,
                    &format!("{field}.size[{k}]"),
                    m.size[k],
                    0.1,
                    3.0,
                    " m",
                )
            };
            let (length_m, width_m) = (size(0)?, size(1)?);
            let speed_mps = in_range(
                path,
                &format!("{field}.speed_mps"),
                m.speed_mps,
                0.01,
                2.0,
                " m/s",
            )?;
            let trigger_radius_m = in_range(
                path,
                &format!("{field}.trigger_radius_m"),
                m.trigger_radius_m,
                0.0,
                20.0,
                " m",
            )?;
            let way = points(path, &format!("{field}.path"), &m.path, 2)?;
            map.check_inside(&format!("{field}.path"), &way)
                .map_err(|e| WorldError::invalid(path, &format!("{field}.path"), e))?;
            let length: f64 = way.windows(2).map(|w| w[0].metric_distance(&w[1])).sum();
            in_range(
                path,
                &format!("{field}.path"),
                length,
                0.1,
                1000.0,
                " m long",
            )?;
            movers.push(Mover {
                length_m,
                width_m,
                speed_mps,
                trigger_radius_m,
                repeat: m.repeat,
                path: way,
            });
        }

        let finish = match (raw.finish, &generated) {
            (Some(f), _) => {
                let s = points(path, "finish.segment", &f.segment, 2)?;
                in_range(
                    path,
                    "finish.segment",
                    s[0].metric_distance(&s[1]),
                    0.1,
                    100.0,
                    " m long",
                )?;
                Some(Segment::new(s[0], s[1]))
            }
            (None, Some(room)) => Some(room.finish),
            (None, None) => None,
        };
        if raw.challenge == Challenge::Escape && finish.is_none() {
            return Err(WorldError::invalid(
                path,
                "finish",
                "an escape scenario needs `[finish] segment = [[x, y], [x, y]]`",
            ));
        }

        let pointmap = pointmap
            .map(Path::to_path_buf)
            .or_else(|| raw.pointmap.map(|p| dir.join(p)));
        let built_pointmap = match (&pointmap, raw.challenge) {
            (None, Challenge::Hospital) => Some(crate::pointmap::build(&map).map_err(|m| {
                WorldError::invalid(
                    path,
                    "pointmap",
                    format!("none given, and none can be built from the map: {m}"),
                )
            })?),
            _ => None,
        };
        let mut cabinets = raw.cabinets;
        let mut drawn = None;
        if let Some(spec) = hospital_spec {
            let given = [
                ("cabinets", !cabinets.is_empty()),
                ("doors", !raw.doors.is_empty()),
                ("obstacles", !obstacles.is_empty()),
                ("people", !people.is_empty()),
            ];
            if let Some((key, _)) = given.iter().find(|(_, g)| *g) {
                return Err(WorldError::invalid(
                    path,
                    key,
                    "`[generate]` draws it for each seed: leave it out",
                ));
            }
            let pm = match (&pointmap, &built_pointmap) {
                (Some(p), _) => PointMap::load(p, Some(&map))?,
                (None, Some(built)) => built.clone(),
                (None, None) => {
                    return Err(WorldError::invalid(
                        path,
                        "pointmap",
                        "missing: a generated hospital places people and checks obstacles on the point map",
                    ));
                }
            };
            let area = match &start {
                Start::Area { polygon, .. } => polygon.clone(),
                Start::At { p, .. } => [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                    .iter()
                    .map(|&(x, y)| p + Vec2::new(x, y) * 0.25)
                    .collect(),
            };
            let d = crate::hospital::generate(&spec, &map, &pm, &area, seed)
                .map_err(|m| WorldError::invalid(path, "generate", format!("seed {seed}: {m}")))?;
            cabinets.clone_from(&d.cabinets);
            closed_doors.clone_from(&d.closed_doors);
            obstacles = d
                .obstacles
                .iter()
                .map(|o| Obstacle {
                    polygon: o.polygon.iter().map(|&[x, y]| Vec2::new(x, y)).collect(),
                    jitter_m: 0.0,
                })
                .collect();
            people = d.persons();
            drawn = Some(d);
        }

        Ok(Self {
            path: path.to_owned(),
            name: raw.name,
            challenge: raw.challenge,
            map,
            map_path: raw.map.as_ref().map(|m| dir.join(m)),
            pointmap,
            built_pointmap,
            cabinets,
            time_limit_s,
            seed,
            start,
            closed_doors,
            obstacles,
            people,
            movers,
            finish,
            noise,
            drawn,
        })
    }
}
