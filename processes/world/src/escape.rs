//! Escape rooms by the 2019 rules: a rectangular room of unknown size with one
//! doorway into a corridor 0.5–1.5 m wide, the finish line more than 3 m into
//! the corridor. [`generate`] builds one from a seed.

use crate::Map;
use crate::geometry::{Segment, Vec2, rotate};
use rand::{Rng, SeedableRng};
use serde::Deserialize;

/// The ranges a generated escape room is drawn from (all in metres).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoomSpec {
    /// Room width range.
    #[serde(default = "default_width")]
    pub width: [f64; 2],
    /// Room depth range.
    #[serde(default = "default_width")]
    pub depth: [f64; 2],
    /// Corridor (and doorway) width range.
    #[serde(default = "default_corridor_width")]
    pub corridor_width: [f64; 2],
    /// Corridor length range; the finish line lies 0.4 m before its end.
    #[serde(default = "default_corridor_length")]
    pub corridor_length: [f64; 2],
}

fn default_width() -> [f64; 2] {
    [3.0, 6.0]
}
fn default_corridor_width() -> [f64; 2] {
    [0.5, 1.5]
}
fn default_corridor_length() -> [f64; 2] {
    [3.8, 5.0]
}

impl Default for RoomSpec {
    fn default() -> Self {
        Self {
            width: default_width(),
            depth: default_width(),
            corridor_width: default_corridor_width(),
            corridor_length: default_corridor_length(),
        }
    }
}

impl RoomSpec {
    /// `Ok` when every range is finite, ordered and within the 2019 rules.
    pub fn validate(&self) -> Result<(), String> {
        let ranges = [
            ("width", self.width, 2.0, 20.0),
            ("depth", self.depth, 2.0, 20.0),
            ("corridor_width", self.corridor_width, 0.5, 1.5),
            ("corridor_length", self.corridor_length, 3.4, 30.0),
        ];
        for (name, [lo, hi], min, max) in ranges {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi && lo >= min && hi <= max) {
                return Err(format!(
                    "`{name}` = [{lo}, {hi}]: expected an ordered range within [{min}, {max}]"
                ));
            }
        }
        if self.corridor_width[1] + 0.6 > self.width[0].min(self.depth[0]) {
            return Err("the corridor must be narrower than the room's walls less 0.6 m".into());
        }
        Ok(())
    }
}

/// A generated escape room.
#[derive(Debug, Clone)]
pub struct Room {
    /// The walls (and a start area).
    pub map: Map,
    /// The finish line across the corridor.
    pub finish: Segment,
    /// Where PICO may start: the room less 0.5 m along every wall.
    pub start_area: Vec<Vec2>,
}

/// Builds the escape room of `seed`.
pub fn generate(spec: &RoomSpec, seed: u64) -> Room {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed ^ 0x0e5c_a9e0);
    let draw = |rng: &mut rand_pcg::Pcg64, [lo, hi]: [f64; 2]| {
        if hi > lo { rng.gen_range(lo..hi) } else { lo }
    };
    let w = draw(&mut rng, spec.width);
    let h = draw(&mut rng, spec.depth);
    let cw = draw(&mut rng, spec.corridor_width);
    let cl = draw(&mut rng, spec.corridor_length);
    let side = rng.gen_range(0..4u32);
    // Built with the doorway in the bottom wall (y = 0); then turned so the
    // doorway lies on `side`, about the room's centre.
    let along = if side % 2 == 0 { w } else { h };
    let (span_w, span_h) = if side % 2 == 0 { (w, h) } else { (h, w) };
    let c = draw(&mut rng, [0.3 + cw / 2.0, along - 0.3 - cw / 2.0]);
    let (xa, xb) = (c - cw / 2.0, c + cw / 2.0);
    let raw = [
        Vec2::new(xb, 0.0),
        Vec2::new(span_w, 0.0),
        Vec2::new(span_w, span_h),
        Vec2::new(0.0, span_h),
        Vec2::new(0.0, 0.0),
        Vec2::new(xa, 0.0),
        Vec2::new(xa, -cl),
        Vec2::new(xb, -cl),
    ];
    let centre = Vec2::new(span_w / 2.0, span_h / 2.0);
    let turn = side as f64 * std::f64::consts::FRAC_PI_2;
    let place = |p: Vec2| rotate(p - centre, turn) + Vec2::new(w / 2.0, h / 2.0);
    let points: Vec<Vec2> = raw.iter().map(|&p| place(p)).collect();
    let walls = vec![
        Segment::new(points[0], points[1]),
        Segment::new(points[1], points[2]),
        Segment::new(points[2], points[3]),
        Segment::new(points[3], points[4]),
        Segment::new(points[4], points[5]),
        Segment::new(points[5], points[6]),
        Segment::new(points[0], points[7]),
    ];
    let finish_y = -(cl - 0.4);
    let finish = Segment::new(
        place(Vec2::new(xa, finish_y)),
        place(Vec2::new(xb, finish_y)),
    );
    let m = 0.5;
    let start_area = vec![
        Vec2::new(m, m),
        Vec2::new(w - m, m),
        Vec2::new(w - m, h - m),
        Vec2::new(m, h - m),
    ];
    let map = Map {
        points,
        walls,
        cabinets: Vec::new(),
        doors: Vec::new(),
        start_area: start_area.clone(),
    };
    Room {
        map,
        finish,
        start_area,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rooms_follow_the_2019_rules_for_many_seeds() {
        let spec = RoomSpec::default();
        for seed in 0..200 {
            let room = generate(&spec, seed);
            let width = room.finish.length();
            assert!(
                (0.5..=1.5).contains(&width),
                "seed {seed}: corridor {width}"
            );
            // The start area lies inside the walls, the finish line outside the room.
            for v in &room.start_area {
                assert!(room.map.encloses(*v), "seed {seed}");
            }
            let mid = (room.finish.a + room.finish.b) * 0.5;
            let (lo, hi) = (Vec2::new(0.0, 0.0), Vec2::new(6.0, 6.0));
            let inside_room = mid.x > lo.x
                && mid.y > lo.y
                && mid.x < hi.x
                && mid.y < hi.y
                && room.map.start_area.len() == 4
                && crate::geometry::point_in_polygon(mid, &room.start_area);
            assert!(!inside_room, "seed {seed}: finish inside the room");
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_room() {
        let a = generate(&RoomSpec::default(), 7);
        let b = generate(&RoomSpec::default(), 7);
        assert_eq!(a.map, b.map);
        assert_ne!(generate(&RoomSpec::default(), 8).map, a.map);
    }
}
