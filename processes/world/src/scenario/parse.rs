//! The scenario file as written (the `Raw*` types) and the checks that turn
//! each part of it into the validated [`Scenario`](super::Scenario) fields,
//! one function per part.

use super::checks::{finite, in_range, points, simple_polygon};
use super::{Challenge, Mover, Obstacle, Person, Start, Yaw};
use crate::geometry::{Segment, Vec2};
use crate::hospital::{Drawn, HospitalSpec};
use crate::{Map, PointMap, WorldError, escape};
use serde::Deserialize;
use std::path::{Path, PathBuf};

#[derive(Debug, Deserialize)]
#[serde(untagged)]
pub(super) enum RawYaw {
    Fixed(f64),
    Word(String),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawStart {
    x: Option<f64>,
    y: Option<f64>,
    yaw: Option<RawYaw>,
    area: Option<Vec<[f64; 2]>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawDoor {
    index: usize,
    closed: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawObstacle {
    polygon: Vec<[f64; 2]>,
    #[serde(default)]
    jitter: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawPerson {
    radius: f64,
    speed: f64,
    path: Vec<[f64; 2]>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawMover {
    size: [f64; 2],
    speed_mps: f64,
    trigger_radius_m: f64,
    #[serde(default)]
    repeat: bool,
    path: Vec<[f64; 2]>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawFinish {
    segment: [[f64; 2]; 2],
}

/// A scenario file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawScenario {
    pub(super) name: String,
    pub(super) challenge: Challenge,
    pub(super) map: Option<String>,
    pub(super) generate: Option<toml::Value>,
    pub(super) pointmap: Option<String>,
    #[serde(default)]
    pub(super) cabinets: Vec<u32>,
    pub(super) time_limit_s: Option<f64>,
    #[serde(default = "default_seed")]
    pub(super) seed: u64,
    pub(super) start: Option<RawStart>,
    #[serde(default)]
    pub(super) doors: Vec<RawDoor>,
    #[serde(default)]
    pub(super) obstacles: Vec<RawObstacle>,
    #[serde(default)]
    pub(super) people: Vec<RawPerson>,
    #[serde(default)]
    pub(super) movers: Vec<RawMover>,
    pub(super) finish: Option<RawFinish>,
    pub(super) noise: Option<toml::Table>,
}

fn default_seed() -> u64 {
    1
}

/// The world a scenario is set in: its map, the escape room drawn for the
/// seed (when `[generate]`d), and a hospital's `[generate]` spec.
pub(super) type World = (Map, Option<escape::Room>, Option<HospitalSpec>);

/// The map: loaded from `map`, or an escape room drawn from `[generate]`
/// for `seed`; a hospital's `[generate]` is checked against its map.
pub(super) fn world(
    path: &Path,
    dir: &Path,
    raw: &RawScenario,
    seed: u64,
) -> Result<World, WorldError> {
    let bad_generate =
        |e: toml::de::Error| WorldError::invalid(path, "generate", e.to_string().trim_end());
    match (&raw.map, raw.generate.clone(), raw.challenge) {
        (Some(m), None, _) => Ok((Map::load(&dir.join(m))?, None, None)),
        (None, Some(g), Challenge::Escape) => {
            let spec: escape::RoomSpec = g.try_into().map_err(bad_generate)?;
            spec.validate()
                .map_err(|m| WorldError::invalid(path, "generate", m))?;
            let room = escape::generate(&spec, seed);
            Ok((room.map.clone(), Some(room), None))
        }
        (Some(m), Some(g), Challenge::Hospital) => {
            let map = Map::load(&dir.join(m))?;
            let spec: HospitalSpec = g.try_into().map_err(bad_generate)?;
            spec.validate(&map)
                .map_err(|m| WorldError::invalid(path, "generate", m))?;
            Ok((map, None, Some(spec)))
        }
        (None, Some(_), Challenge::Hospital) => Err(WorldError::invalid(
            path,
            "map",
            "missing: a generated hospital is drawn on a map: give `map` and `pointmap`",
        )),
        (Some(_), Some(_), Challenge::Escape) => Err(WorldError::invalid(
            path,
            "map",
            "give either `map` or `[generate]`, not both",
        )),
        (None, None, _) => Err(WorldError::invalid(
            path,
            "map",
            "missing: expected a map file path (or a `[generate]` table for an escape room)",
        )),
    }
}

/// `time_limit_s`, or the challenge's default (300 s escape, 900 s hospital).
pub(super) fn time_limit(path: &Path, raw: &RawScenario) -> Result<f64, WorldError> {
    match raw.time_limit_s {
        Some(t) => in_range(path, "time_limit_s", t, 1.0, 86_400.0, " s"),
        None => Ok(match raw.challenge {
            Challenge::Escape => 300.0,
            Challenge::Hospital => 900.0,
        }),
    }
}

/// Every cabinet named exists on the map, and a hospital that draws none
/// names at least one.
pub(super) fn check_cabinets(
    path: &Path,
    raw: &RawScenario,
    map: &Map,
    drawn: bool,
) -> Result<(), WorldError> {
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
    if raw.challenge == Challenge::Hospital && raw.cabinets.is_empty() && !drawn {
        return Err(WorldError::invalid(
            path,
            "cabinets",
            "a hospital scenario needs at least one cabinet to visit",
        ));
    }
    Ok(())
}

/// `start.yaw`: radians, `"random"`, or absent (random).
fn yaw(path: &Path, y: Option<RawYaw>) -> Result<Yaw, WorldError> {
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
}

/// `[start]`: a point inside the walls, an area, or (without either) the
/// map's or the generated room's start area.
pub(super) fn start(
    path: &Path,
    raw: Option<RawStart>,
    map: &Map,
    room: Option<&escape::Room>,
) -> Result<Start, WorldError> {
    let Some(raw) = raw else {
        // A generated room's own start area comes first.
        return match room {
            Some(room) => Ok(Start::Area {
                polygon: room.start_area.clone(),
                yaw: Yaw::Random,
            }),
            None => no_start(path, map, None, Yaw::Random),
        };
    };
    match raw {
        RawStart {
            x: Some(x),
            y: Some(y),
            yaw: heading,
            area: None,
        } => {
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
            Ok(Start::At {
                p,
                yaw: yaw(path, heading)?,
            })
        }
        RawStart {
            x: None,
            y: None,
            yaw: heading,
            area: Some(area),
        } => {
            let polygon = points(path, "start.area", &area, 3)?;
            simple_polygon(path, "start.area", &polygon)?;
            map.check_inside("start.area", &polygon)
                .map_err(|m| WorldError::invalid(path, "start.area", m))?;
            Ok(Start::Area {
                polygon,
                yaw: yaw(path, heading)?,
            })
        }
        RawStart {
            x: None,
            y: None,
            yaw: heading,
            area: None,
        } => no_start(path, map, room, yaw(path, heading)?),
        _ => Err(bad_start(path)),
    }
}

/// The start area when `[start]` gives no place: the map's, else the
/// generated room's.
fn no_start(
    path: &Path,
    map: &Map,
    room: Option<&escape::Room>,
    yaw: Yaw,
) -> Result<Start, WorldError> {
    if !map.start_area.is_empty() {
        Ok(Start::Area {
            polygon: map.start_area.clone(),
            yaw,
        })
    } else if let Some(room) = room {
        Ok(Start::Area {
            polygon: room.start_area.clone(),
            yaw,
        })
    } else {
        Err(bad_start(path))
    }
}

fn bad_start(path: &Path) -> WorldError {
    WorldError::invalid(
        path,
        "start",
        "expected `x` and `y`, or `area = [[x, y], ...]`, or a map with a start area",
    )
}

/// `[[doors]]`: the indices of the closed doors, each a door of the map.
pub(super) fn closed_doors(
    path: &Path,
    doors: &[RawDoor],
    map: &Map,
) -> Result<Vec<usize>, WorldError> {
    let mut closed = Vec::new();
    for (i, d) in doors.iter().enumerate() {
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
            closed.push(d.index);
        }
    }
    Ok(closed)
}

/// `[[obstacles]]`: simple polygons inside the walls, jitter 0–1 m.
pub(super) fn obstacles(
    path: &Path,
    raw: &[RawObstacle],
    map: &Map,
) -> Result<Vec<Obstacle>, WorldError> {
    raw.iter()
        .enumerate()
        .map(|(i, o)| {
            let field = format!("obstacles[{i}]");
            let polygon = points(path, &format!("{field}.polygon"), &o.polygon, 3)?;
            simple_polygon(path, &format!("{field}.polygon"), &polygon)?;
            map.check_inside(&field, &polygon)
                .map_err(|m| WorldError::invalid(path, &field, m))?;
            let jitter_m = in_range(path, &format!("{field}.jitter"), o.jitter, 0.0, 1.0, " m")?;
            Ok(Obstacle { polygon, jitter_m })
        })
        .collect()
}

/// The length of a polyline.
fn polyline_length(points: &[Vec2]) -> f64 {
    points.windows(2).map(|w| w[0].metric_distance(&w[1])).sum()
}

/// `[[people]]`: radius 0.05–1 m, speed 0–3 m/s, a path at least 0.1 m long.
pub(super) fn people(path: &Path, raw: &[RawPerson]) -> Result<Vec<Person>, WorldError> {
    raw.iter()
        .enumerate()
        .map(|(i, p)| {
            let field = format!("people[{i}]");
            let radius_m = in_range(path, &format!("{field}.radius"), p.radius, 0.05, 1.0, " m")?;
            let speed_mps = in_range(path, &format!("{field}.speed"), p.speed, 0.0, 3.0, " m/s")?;
            let path_pts = points(path, &format!("{field}.path"), &p.path, 2)?;
            let length = polyline_length(&path_pts);
            if length < 0.1 {
                return Err(WorldError::invalid(
                    path,
                    &format!("{field}.path"),
                    format!(
                        "the path is {length:.2} m long: expected at least 0.1 m (a person who stands still is an obstacle)"
                    ),
                ));
            }
            Ok(Person {
                radius_m,
                speed_mps,
                path: path_pts,
            })
        })
        .collect()
}

/// `[[movers]]`: size 0.1–3 m, speed 0.01–2 m/s, trigger radius 0–20 m, a
/// way inside the walls 0.1–1000 m long.
pub(super) fn movers(path: &Path, raw: &[RawMover], map: &Map) -> Result<Vec<Mover>, WorldError> {
    raw.iter()
        .enumerate()
        .map(|(i, m)| {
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
            in_range(
                path,
                &format!("{field}.path"),
                polyline_length(&way),
                0.1,
                1000.0,
                " m long",
            )?;
            Ok(Mover {
                length_m,
                width_m,
                speed_mps,
                trigger_radius_m,
                repeat: m.repeat,
                path: way,
            })
        })
        .collect()
}

/// `[finish]`, or the generated room's; an escape needs one.
pub(super) fn finish(
    path: &Path,
    raw: Option<RawFinish>,
    room: Option<&escape::Room>,
    challenge: Challenge,
) -> Result<Option<Segment>, WorldError> {
    let finish = match (raw, room) {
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
    if challenge == Challenge::Escape && finish.is_none() {
        return Err(WorldError::invalid(
            path,
            "finish",
            "an escape scenario needs `[finish] segment = [[x, y], [x, y]]`",
        ));
    }
    Ok(finish)
}

/// The point map a hospital scenario without one gets, built from its map.
pub(super) fn built_pointmap(
    path: &Path,
    pointmap: Option<&PathBuf>,
    map: &Map,
    challenge: Challenge,
) -> Result<Option<PointMap>, WorldError> {
    match (pointmap, challenge) {
        (None, Challenge::Hospital) => Ok(Some(crate::pointmap::build(map).map_err(|m| {
            WorldError::invalid(
                path,
                "pointmap",
                format!("none given, and none can be built from the map: {m}"),
            )
        })?)),
        _ => Ok(None),
    }
}

/// A hospital's `[generate]` drawn for `seed` on `map` and its point map,
/// keeping PICO's start clear; the scenario must leave out what it draws.
pub(super) fn draw_hospital(
    path: &Path,
    raw: &RawScenario,
    spec: &HospitalSpec,
    map: &Map,
    pointmap: (Option<&PathBuf>, Option<&PointMap>),
    start: &Start,
    seed: u64,
) -> Result<Drawn, WorldError> {
    let given = [
        ("cabinets", !raw.cabinets.is_empty()),
        ("doors", !raw.doors.is_empty()),
        ("obstacles", !raw.obstacles.is_empty()),
        ("people", !raw.people.is_empty()),
    ];
    if let Some((key, _)) = given.iter().find(|(_, g)| *g) {
        return Err(WorldError::invalid(
            path,
            key,
            "`[generate]` draws it for each seed: leave it out",
        ));
    }
    let pm = match pointmap {
        (Some(p), _) => PointMap::load(p, Some(map))?,
        (None, Some(built)) => built.clone(),
        (None, None) => {
            return Err(WorldError::invalid(
                path,
                "pointmap",
                "missing: a generated hospital places people and checks obstacles on the point map",
            ));
        }
    };
    let area = match start {
        Start::Area { polygon, .. } => polygon.clone(),
        Start::At { p, .. } => [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
            .iter()
            .map(|&(x, y)| p + Vec2::new(x, y) * 0.25)
            .collect(),
    };
    crate::hospital::generate(spec, map, &pm, &area, seed)
        .map_err(|m| WorldError::invalid(path, "generate", format!("seed {seed}: {m}")))
}
