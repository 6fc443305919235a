//! Scenario files (TOML): which challenge, which map, where PICO starts, doors,
//! obstacles, people, the finish line, noise, time limit and seed.
//!
//! Paths inside a scenario are relative to the scenario file. Every key is
//! documented in `config/README.md`.

mod checks;
mod parse;

use crate::geometry::{Segment, Vec2};
use crate::hospital::Drawn;
use crate::{Map, NoiseModel, PointMap, WorldError};
use checks::{check_name, noise};
use parse::RawScenario;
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
        let mut raw: RawScenario = toml::from_str(text)
            .map_err(|e| WorldError::invalid(path, "", e.to_string().trim_end().to_owned()))?;
        check_name(path, &raw.name)?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let seed = seed.unwrap_or(raw.seed);
        let noise = noise(path, raw.noise.clone())?;
        let (map, room, hospital_spec) = parse::world(path, dir, &raw, seed)?;
        let time_limit_s = parse::time_limit(path, &raw)?;
        parse::check_cabinets(path, &raw, &map, hospital_spec.is_some())?;
        let start = parse::start(path, raw.start.take(), &map, room.as_ref())?;
        let mut closed_doors = parse::closed_doors(path, &raw.doors, &map)?;
        let mut obstacles = parse::obstacles(path, &raw.obstacles, &map)?;
        let mut people = parse::people(path, &raw.people)?;
        let movers = parse::movers(path, &raw.movers, &map)?;
        let finish = parse::finish(path, raw.finish.take(), room.as_ref(), raw.challenge)?;
        let pointmap = pointmap
            .map(Path::to_path_buf)
            .or_else(|| raw.pointmap.as_ref().map(|p| dir.join(p)));
        let built_pointmap = parse::built_pointmap(path, pointmap.as_ref(), &map, raw.challenge)?;
        let mut cabinets = raw.cabinets.clone();
        let mut drawn = None;
        if let Some(spec) = hospital_spec {
            let d = parse::draw_hospital(
                path,
                &raw,
                &spec,
                &map,
                (pointmap.as_ref(), built_pointmap.as_ref()),
                &start,
                seed,
            )?;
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
