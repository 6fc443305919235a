//! What is solid in the simulated world, the people walking in it and the
//! boxes that wake.

use crate::mover::Mover;
use pico_world::geometry::{Rect, Segment, Vec2, point_in_polygon};
use pico_world::scenario::{Start, Yaw};
use pico_world::{Pose2, Scenario, footprint};
use rand::Rng;

/// A person walking a looped path.
#[derive(Debug, Clone)]
pub struct Walker {
    /// Radius of the person.
    pub radius_m: f64,
    speed_mps: f64,
    /// The closed loop walked (a path A, B, C is walked A→B→C→A).
    pub path: Vec<Vec2>,
    loop_len: f64,
    s: f64,
    /// +1 walking the loop forwards, -1 backwards (after turning back).
    dir: f64,
    /// How long PICO has kept the walker from walking on, s.
    held_s: f64,
}

impl Walker {
    /// Where the walker is at arc position `s`.
    fn at(&self, s: f64) -> Vec2 {
        let n = self.path.len();
        if n == 1 || self.loop_len <= 0.0 {
            return self.path[0];
        }
        let mut s = s.rem_euclid(self.loop_len);
        for i in 0..n {
            let (a, b) = (self.path[i], self.path[(i + 1) % n]);
            let len = a.metric_distance(&b);
            if s <= len && len > 0.0 {
                return a + (b - a) * (s / len);
            }
            s -= len;
        }
        self.path[0]
    }

    /// Where the walker is now.
    pub fn position(&self) -> Vec2 {
        self.at(self.s)
    }
}

/// The simulated world: static solids (walls, cabinets, closed doors, obstacles)
/// and walkers.
#[derive(Debug, Clone)]
pub struct SimWorld {
    /// Every solid segment.
    pub solids: Vec<Segment>,
    /// The obstacles as placed this run (after jitter).
    pub obstacles: Vec<Vec<Vec2>>,
    /// The walkers.
    pub walkers: Vec<Walker>,
    /// The boxes that wake.
    pub movers: Vec<Mover>,
}

/// How far a walker keeps from PICO's footprint before it stops and waits.
const WALKER_CLEARANCE_M: f64 = 0.1;
/// How long a walker waits for PICO to make way before turning back, s.
const WALKER_PATIENCE_S: f64 = 3.0;

impl SimWorld {
    /// Builds the world of `scenario`, drawing obstacle jitter and walkers'
    /// phases from `rng`.
    pub fn new(scenario: &Scenario, rng: &mut impl Rng) -> Self {
        let map = &scenario.map;
        let mut solids = map.walls.clone();
        for c in &map.cabinets {
            solids.extend_from_slice(&c.sides);
        }
        for &d in &scenario.closed_doors {
            solids.push(map.doors[d]);
        }
        let mut obstacles = Vec::new();
        for o in &scenario.obstacles {
            let j = o.jitter_m;
            let shift = if j > 0.0 {
                Vec2::new(rng.gen_range(-j..=j), rng.gen_range(-j..=j))
            } else {
                Vec2::default()
            };
            let poly: Vec<Vec2> = o.polygon.iter().map(|&p| p + shift).collect();
            for i in 0..poly.len() {
                solids.push(Segment::new(poly[i], poly[(i + 1) % poly.len()]));
            }
            obstacles.push(poly);
        }
        let walkers = scenario
            .people
            .iter()
            .map(|p| {
                let n = p.path.len();
                let loop_len = if n < 2 {
                    0.0
                } else {
                    (0..n)
                        .map(|i| p.path[i].metric_distance(&p.path[(i + 1) % n]))
                        .sum()
                };
                let s = if loop_len > 0.0 {
                    rng.gen_range(0.0..loop_len)
                } else {
                    0.0
                };
                Walker {
                    radius_m: p.radius_m,
                    speed_mps: p.speed_mps,
                    path: p.path.clone(),
                    loop_len,
                    s,
                    dir: 1.0,
                    held_s: 0.0,
                }
            })
            .collect();
        Self {
            solids,
            obstacles,
            walkers,
            movers: scenario.movers.iter().map(Mover::new).collect(),
        }
    }

    /// The walkers as circles.
    pub fn circles(&self) -> Vec<(Vec2, f64)> {
        self.walkers
            .iter()
            .map(|w| (w.position(), w.radius_m))
            .collect()
    }

    /// Whether a rectangle touches anything solid or anybody.
    pub fn touches(&self, rect: &Rect) -> bool {
        rect.touches_any(&self.solids)
            || self
                .walkers
                .iter()
                .any(|w| rect.touches_circle(w.position(), w.radius_m))
            || self.movers.iter().any(|m| m.touches(rect))
    }

    /// What the laser sees as segments: the solids, and the movers where
    /// they are now.
    pub fn segments(&self) -> std::borrow::Cow<'_, [Segment]> {
        if self.movers.is_empty() {
            std::borrow::Cow::Borrowed(&self.solids)
        } else {
            let mut all = self.solids.clone();
            all.extend(self.movers.iter().flat_map(Mover::sides));
            std::borrow::Cow::Owned(all)
        }
    }

    /// Moves the movers on by `dt` (waking those PICO has come near).
    pub fn step_movers(&mut self, dt: f64, robot: &Rect) {
        for m in &mut self.movers {
            m.step(dt, robot);
        }
    }

    /// Moves the walkers on by `dt`; one who would come closer than the
    /// clearance to PICO (and closer than it is) stops and waits instead of
    /// walking through the robot, and turns back when PICO has not made way within
    /// [`WALKER_PATIENCE_S`] (as a person in a doorway would).
    pub fn step_walkers(&mut self, dt: f64, robot: &Rect) {
        for w in &mut self.walkers {
            if w.loop_len <= 0.0 || w.speed_mps <= 0.0 {
                continue;
            }
            let next = w.s + w.dir * w.speed_mps * dt;
            // A step that keeps clear, or takes the walker away from PICO, is
            // taken.
            let keep = w.radius_m + WALKER_CLEARANCE_M;
            let (now_d, next_d) = (robot.distance(w.position()), robot.distance(w.at(next)));
            if next_d < keep && next_d < now_d {
                w.held_s += dt;
                if w.held_s > WALKER_PATIENCE_S {
                    w.dir = -w.dir;
                    w.held_s = 0.0;
                }
            } else {
                w.s = next.rem_euclid(w.loop_len);
                w.held_s = 0.0;
            }
        }
    }

    /// Draws PICO's start pose: a point of the start area (or the start point)
    /// and a heading, such that the footprint keeps 0.1 m from everything.
    pub fn draw_start(&self, start: &Start, rng: &mut impl Rng) -> Option<Pose2> {
        let yaw_of = |yaw: &Yaw, rng: &mut dyn rand::RngCore| match yaw {
            Yaw::Fixed(y) => *y,
            Yaw::Random => rng.gen_range(-std::f64::consts::PI..std::f64::consts::PI),
        };
        let clear = |pose: Pose2| {
            let mut r = footprint(pose);
            r.half_x += 0.1;
            r.half_y += 0.1;
            !self.touches(&r)
        };
        match start {
            Start::At { p, yaw } => {
                for _ in 0..100 {
                    let pose = Pose2 {
                        p: *p,
                        yaw: yaw_of(yaw, rng),
                    };
                    if clear(pose) {
                        return Some(pose);
                    }
                }
                None
            }
            Start::Area { polygon, yaw } => {
                let (mut lo, mut hi) = (polygon[0], polygon[0]);
                for v in polygon {
                    lo = Vec2::new(lo.x.min(v.x), lo.y.min(v.y));
                    hi = Vec2::new(hi.x.max(v.x), hi.y.max(v.y));
                }
                for _ in 0..10_000 {
                    let p = Vec2::new(rng.gen_range(lo.x..=hi.x), rng.gen_range(lo.y..=hi.y));
                    if !point_in_polygon(p, polygon) {
                        continue;
                    }
                    let pose = Pose2 {
                        p,
                        yaw: yaw_of(yaw, rng),
                    };
                    if clear(pose) {
                        return Some(pose);
                    }
                }
                None
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pico_world::Pose2;

    fn walker(from: Vec2, to: Vec2) -> Walker {
        Walker {
            radius_m: 0.2,
            speed_mps: 0.5,
            path: vec![from, to],
            loop_len: 2.0 * from.metric_distance(&to),
            s: 0.0,
            dir: 1.0,
            held_s: 0.0,
        }
    }

    #[test]
    fn a_walker_held_up_by_pico_waits_then_turns_back() {
        let mut world = SimWorld {
            solids: Vec::new(),
            obstacles: Vec::new(),
            walkers: vec![walker(Vec2::new(0.0, 0.0), Vec2::new(4.0, 0.0))],
            movers: Vec::new(),
        };
        // PICO stands across the walker's path, 1.5 m ahead.
        let robot = footprint(Pose2::new(1.5, 0.0, 0.0));
        let dt = 1.0 / 30.0;
        for _ in 0..60 {
            world.step_walkers(dt, &robot);
        }
        let held = world.walkers[0].position();
        assert!(
            held.x > 0.85 && held.x < 1.2,
            "stopped before PICO: {held:?}"
        );
        for _ in 0..60 {
            world.step_walkers(dt, &robot);
        }
        assert!(!world.touches(&robot));
        for _ in 0..60 {
            world.step_walkers(dt, &robot);
        }
        let back = world.walkers[0].position();
        assert!(back.x < held.x - 0.3, "turned back: {back:?}");
    }
}
