//! Variant `particles`: Monte Carlo localisation in the manner of AMCL.
//!
//! - A **likelihood field** precomputed from the map: for every 2 cm cell the
//!   distance to the nearest wall or cabinet side.
//! - A **motion model** from odometry: each particle moves by the odometry's
//!   step with noise growing with the distance and the turn.
//! - A **measurement model** on a subsample of the beams: a Gaussian in the
//!   distance from the beam's end to the nearest wall, mixed with a uniform
//!   floor, so beams that hit people and unmapped obstacles cannot drag the
//!   estimate (they cost every particle about the same).
//! - **Low-variance resampling** when the effective sample size drops.
//! - **Recovery**: short- and long-term averages of the measurement
//!   likelihood; when the short one collapses below the long one, random
//!   particles are injected over the free map.
//! - **Global initialisation** over the start area with the heading unknown,
//!   with many particles that are thinned once the cloud has converged.

use nalgebra::Point2;
use pico_ipc_types::LocaliserStatus;
use pico_world::geometry::Segment;
use pico_world::{Map, Pose2, Vec2, wrap_angle};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rand_pcg::Pcg64;

mod config;
pub use config::ParticlesConfig;

/// The distance from every cell of a grid over the map to the nearest wall.
#[derive(Debug, Clone)]
pub struct LikelihoodField {
    origin: Vec2,
    res: f64,
    w: usize,
    h: usize,
    dist: Vec<f32>,
    max_dist: f64,
    /// Cells inside solid matter (a thick wall's interior, outside the
    /// building, a cabinet), when the walls close into loops; else empty.
    solid: Vec<bool>,
}

impl LikelihoodField {
    /// Precomputes the field of `walls` over `lo`..`hi` at `res` metres per cell.
    pub fn new(walls: &[Segment], lo: Vec2, hi: Vec2, res: f64, max_dist: f64) -> Self {
        let origin = lo - Vec2::new(max_dist, max_dist);
        let w = ((hi.x - lo.x + 2.0 * max_dist) / res).ceil() as usize + 1;
        let h = ((hi.y - lo.y + 2.0 * max_dist) / res).ceil() as usize + 1;
        let mut dist = vec![max_dist as f32; w * h];
        for (j, row) in dist.chunks_mut(w).enumerate() {
            for (i, d) in row.iter_mut().enumerate() {
                let p = origin + Vec2::new(i as f64 * res, j as f64 * res);
                let near = walls.iter().map(|s| s.distance(p)).fold(max_dist, f64::min);
                *d = near as f32;
            }
        }
        Self {
            origin,
            res,
            w,
            h,
            dist,
            max_dist,
            solid: Vec::new(),
        }
    }

    /// Marks the cells outside the free space bounded by `loops` (closed
    /// wall chains; a point is free inside an odd number of them) or inside
    /// one of `blocks` (cabinets).
    pub fn with_solid(mut self, loops: &[Vec<Vec2>], blocks: &[Vec<Vec2>]) -> Self {
        if loops.is_empty() {
            return self;
        }
        let mut solid = vec![false; self.w * self.h];
        for (j, row) in solid.chunks_mut(self.w).enumerate() {
            for (i, cell) in row.iter_mut().enumerate() {
                let p = self.origin + Vec2::new(i as f64 * self.res, j as f64 * self.res);
                *cell = !crate::walls::is_free(p, loops, blocks);
            }
        }
        self.solid = solid;
        self
    }

    /// Whether `p` lies in solid matter (never without loops; off the grid
    /// is outside the building).
    pub fn solid(&self, p: Vec2) -> bool {
        if self.solid.is_empty() {
            return false;
        }
        self.cell(p).is_none_or(|k| self.solid[k])
    }

    /// The index of the cell holding `p`, if it is on the grid.
    fn cell(&self, p: Vec2) -> Option<usize> {
        let i = ((p.x - self.origin.x) / self.res).round();
        let j = ((p.y - self.origin.y) / self.res).round();
        (i >= 0.0 && j >= 0.0 && i < self.w as f64 && j < self.h as f64)
            .then(|| j as usize * self.w + i as usize)
    }

    /// Distance to the nearest wall at `p` (the cap outside the grid).
    pub fn distance(&self, p: Vec2) -> f64 {
        self.cell(p)
            .map_or(self.max_dist, |k| f64::from(self.dist[k]))
    }
}

#[derive(Debug, Clone, Copy)]
struct Particle {
    pose: Pose2,
    weight: f64,
}

/// The `particles` localiser's state.
#[derive(Debug, Clone)]
pub struct ParticlesLocaliser {
    cfg: ParticlesConfig,
    field: LikelihoodField,
    map: Map,
    particles: Vec<Particle>,
    rng: Pcg64,
    last_odometry: Option<Pose2>,
    status: LocaliserStatus,
    estimate: Pose2,
    spread: (f64, f64),
    w_slow: f64,
    w_fast: f64,
    converged_for: u32,
    /// What the laser cannot see through (the start's see-through check).
    solids: crate::walls::Solids,
    /// Radians turned since the cloud converged.
    looked_rad: f64,
    /// Where the current search was seeded (`reset` without a heading);
    /// `None`: the start area.
    search_around: Option<Vec2>,
}

/// A start is trusted once PICO has turned this far with the cloud
/// converged (the laser's ±2 rad and half a turn cover the room: a room
/// matching turned half round shows its doorway on the way), rad.
const LOOK_AROUND_RAD: f64 = std::f64::consts::PI;
/// While starting, a converged cloud from whose estimate more than this
/// share of the scan's points lies beyond a map wall is scattered again.
const THROUGH_WALLS_MAX: f64 = 0.02;

/// A draw from the standard normal distribution.
fn gaussian(rng: &mut impl Rng) -> f64 {
    rng.sample(StandardNormal)
}

impl ParticlesLocaliser {
    /// A localiser on `map` that initialises globally over the start area (or
    /// the whole map without one), heading unknown. `seed` makes it repeatable.
    pub fn new(cfg: ParticlesConfig, map: &Map, seed: u64) -> Self {
        let walls: Vec<Segment> = crate::walls::map_walls(map);
        let (lo, hi) = map.bounds();
        let blocks: Vec<Vec<Vec2>> = map
            .cabinets
            .iter()
            .map(|c| c.sides.iter().map(|e| e.a).collect())
            .collect();
        let field = LikelihoodField::new(&walls, lo, hi, 0.02, cfg.max_dist_m)
            .with_solid(&crate::walls::wall_loops(&map.walls), &blocks);
        let mut me = Self {
            cfg,
            field,
            map: map.clone(),
            particles: Vec::new(),
            rng: Pcg64::seed_from_u64(seed),
            last_odometry: None,
            status: LocaliserStatus::Initialising,
            estimate: Pose2::default(),
            spread: (f64::INFINITY, f64::INFINITY),
            w_slow: 0.0,
            w_fast: 0.0,
            converged_for: 0,
            solids: crate::walls::Solids::of(map),
            looked_rad: 0.0,
            search_around: None,
        };
        me.scatter_over_start();
        me
    }

    fn scatter_over_start(&mut self) {
        let n = self.cfg.init_particles;
        let area = self.map.start_area.clone();
        let (lo, hi) = if area.is_empty() {
            self.map.bounds()
        } else {
            area.iter().fold(
                (Vec2::new(f64::MAX, f64::MAX), Vec2::new(f64::MIN, f64::MIN)),
                |(lo, hi), p| {
                    (
                        Vec2::new(lo.x.min(p.x), lo.y.min(p.y)),
                        Vec2::new(hi.x.max(p.x), hi.y.max(p.y)),
                    )
                },
            )
        };
        self.particles.clear();
        let mut tries = 0;
        while self.particles.len() < n && tries < 100 * n {
            tries += 1;
            let p = Vec2::new(
                self.rng.gen_range(lo.x..=hi.x),
                self.rng.gen_range(lo.y..=hi.y),
            );
            let inside = if area.is_empty() {
                self.free(p)
            } else {
                self.map.in_start_area(p)
            };
            if inside {
                let yaw = self
                    .rng
                    .gen_range(-std::f64::consts::PI..std::f64::consts::PI);
                self.particles.push(Particle {
                    pose: Pose2 { p, yaw },
                    weight: 1.0 / n as f64,
                });
            }
        }
        self.status = LocaliserStatus::Initialising;
    }

    /// Whether `p` is free space inside the map, clear of walls.
    fn free(&self, p: Vec2) -> bool {
        self.map.encloses(p) && self.field.distance(p) > 0.2
    }

    /// Re-seeds the cloud around a known pose (a hot swap, `mission/initial-pose`):
    /// tracking at once. Without a heading, initialises over a disc around `p`.
    pub fn reset(&mut self, p: Vec2, yaw: Option<f64>) {
        self.search_around = yaw.is_none().then_some(p);
        let n = self.cfg.particles;
        self.particles.clear();
        for _ in 0..n {
            let pose = match yaw {
                Some(y) => Pose2 {
                    p: p + Vec2::new(
                        0.02 * gaussian(&mut self.rng),
                        0.02 * gaussian(&mut self.rng),
                    ),
                    yaw: wrap_angle(y + 0.02 * gaussian(&mut self.rng)),
                },
                None => Pose2 {
                    p: p + Vec2::new(0.2 * gaussian(&mut self.rng), 0.2 * gaussian(&mut self.rng)),
                    yaw: self
                        .rng
                        .gen_range(-std::f64::consts::PI..std::f64::consts::PI),
                },
            };
            self.particles.push(Particle {
                pose,
                weight: 1.0 / n as f64,
            });
        }
        self.estimate_pose();
        self.status = if yaw.is_some() {
            LocaliserStatus::Tracking
        } else {
            LocaliserStatus::Initialising
        };
    }

    /// The estimate and its status.
    pub fn pose(&self) -> (Pose2, LocaliserStatus) {
        (self.estimate, self.status)
    }

    /// The cloud's one-sigma position and heading spread.
    pub fn spread(&self) -> (f64, f64) {
        self.spread
    }

    /// Particles now.
    pub fn len(&self) -> usize {
        self.particles.len()
    }

    /// Whether there are no particles (never, after construction).
    pub fn is_empty(&self) -> bool {
        self.particles.is_empty()
    }

    /// Takes `odometry` as the odometry pose the estimate stands at (after a
    /// seed from another localiser's pose).
    pub fn set_odometry_origin(&mut self, odometry: Pose2) {
        self.last_odometry = Some(odometry);
    }

    /// Moves every particle by the odometry's step since the last call.
    pub fn odometry(&mut self, odometry: Pose2) {
        let Some(prev) = self.last_odometry.replace(odometry) else {
            return;
        };
        let step = prev.delta_to(&odometry);
        self.looked_rad += step.yaw.abs();
        let dist = step.p.norm();
        let c = &self.cfg;
        let s_xy = c.noise_xy_per_m * dist + c.jitter_m;
        let s_yaw = c.noise_yaw_per_rad * step.yaw.abs() + c.noise_yaw_per_m * dist + c.jitter_rad;
        self.estimate = self.estimate * step;
        for p in &mut self.particles {
            let noisy = Pose2::new(
                step.p.x + s_xy * gaussian(&mut self.rng),
                step.p.y + s_xy * gaussian(&mut self.rng),
                step.yaw + s_yaw * gaussian(&mut self.rng),
            );
            p.pose = p.pose * noisy;
        }
    }

    /// Weighs the cloud by one scan's points (robot frame) and resamples.
    pub fn scan(&mut self, points: &[Vec2]) {
        // Each used beam's end, and the point 8 cm before it.
        let used: Vec<(Vec2, Vec2)> = points
            .iter()
            .step_by(self.cfg.beam_step)
            .map(|&b| {
                let r = b.norm();
                (
                    b,
                    if r > 0.1 {
                        b * ((r - 0.08) / r)
                    } else {
                        b * 0.0
                    },
                )
            })
            .collect();
        if used.is_empty() {
            return;
        }
        let c = &self.cfg;
        let inv = 1.0 / (2.0 * c.hit_sigma_m * c.hit_sigma_m);
        let floor = c.z_rand;
        let mut log_w = Vec::with_capacity(self.particles.len());
        for p in &self.particles {
            let frame = p.pose.isometry();
            let mut sum = 0.0;
            for (b, before) in &used {
                let w = frame.transform_point(&Point2::from(*b)).coords;
                // A beam cannot have passed through solid matter on its way:
                // a pose that puts the point just before its end inside a
                // wall (matching the far face of a thick wall) is unlikely.
                let pre = frame.transform_point(&Point2::from(*before)).coords;
                if self.field.solid(pre) {
                    sum += (0.1 * floor).ln();
                    continue;
                }
                let d = self.field.distance(w);
                sum += ((1.0 - floor) * (-d * d * inv).exp() + floor).ln();
            }
            log_w.push(sum);
        }
        // Normalise in log space; the mean per-beam likelihood drives recovery.
        let best = log_w.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mut total = 0.0;
        for (p, lw) in self.particles.iter_mut().zip(&log_w) {
            p.weight *= (lw - best).exp();
            total += p.weight;
        }
        if !(total > 0.0 && total.is_finite()) {
            let n = self.particles.len() as f64;
            self.particles.iter_mut().for_each(|p| p.weight = 1.0 / n);
        } else {
            self.particles.iter_mut().for_each(|p| p.weight /= total);
        }
        let mean_beam = (log_w.iter().sum::<f64>() / log_w.len() as f64 / used.len() as f64).exp();
        if self.w_slow == 0.0 {
            self.w_slow = mean_beam;
            self.w_fast = mean_beam;
        } else {
            self.w_slow += c.alpha_slow * (mean_beam - self.w_slow);
            self.w_fast += c.alpha_fast * (mean_beam - self.w_fast);
        }
        let prior = self.estimate;
        self.estimate_pose();
        let steady = self.estimate.p.metric_distance(&prior.p) < 0.01
            && wrap_angle(self.estimate.yaw - prior.yaw).abs() < 0.01;
        self.update_status(steady);
        if self.status == LocaliserStatus::Initialising
            && self.converged_for > 0
            && self.solids.seen_through(points, self.estimate) > THROUGH_WALLS_MAX
        {
            // Settled on a pose this view contradicts (the laser sees
            // through a wall from it): search again where this search began.
            match self.search_around {
                Some(p) => self.reset(p, None),
                None => self.scatter_over_start(),
            }
            self.converged_for = 0;
            return;
        }
        let n_eff = 1.0
            / self
                .particles
                .iter()
                .map(|p| p.weight * p.weight)
                .sum::<f64>();
        if n_eff < self.cfg.resample_below * self.particles.len() as f64 {
            self.resample();
        }
    }

    /// Tracking once the cloud has been tight and its estimate `steady` (moving
    /// with the odometry only) for `converged-scans` scans; lost when a
    /// tracked cloud spreads.
    fn update_status(&mut self, steady: bool) {
        let (sxy, syaw) = self.spread;
        let converged = steady && sxy < self.cfg.converged_m && syaw < self.cfg.converged_rad;
        self.converged_for = if converged { self.converged_for + 1 } else { 0 };
        if self.converged_for <= 1 {
            self.looked_rad = 0.0;
        }
        let enough = self.converged_for >= self.cfg.converged_scans;
        self.status = match self.status {
            LocaliserStatus::Tracking if sxy > self.cfg.lost_m => LocaliserStatus::Lost,
            LocaliserStatus::Tracking => LocaliserStatus::Tracking,
            LocaliserStatus::Initialising if enough && self.looked_rad >= LOOK_AROUND_RAD => {
                LocaliserStatus::Tracking
            }
            LocaliserStatus::Lost if enough => LocaliserStatus::Tracking,
            s => s,
        };
    }

    /// Low-variance resampling to the tracking size once converged, with
    /// random particles injected over the free map when the short-term
    /// likelihood has collapsed below the long-term one.
    fn resample(&mut self) {
        let n = if self.status == LocaliserStatus::Tracking {
            self.cfg.particles
        } else {
            self.particles.len().max(self.cfg.particles)
        };
        // Recovery only when the measurements have collapsed, not merely
        // worsened: a closed door or a person in view lowers the likelihood
        // a little, and random particles then find "better" poses behind
        // the door. A lost cloud always gets them.
        let ratio = self.w_fast / self.w_slow.max(1e-12);
        let inject = match self.status {
            LocaliserStatus::Initialising => 0.0,
            LocaliserStatus::Lost => 0.05,
            LocaliserStatus::Tracking if ratio < self.cfg.collapse_ratio => 0.02,
            LocaliserStatus::Tracking => 0.0,
        };
        let step = 1.0 / n as f64;
        let mut r = self.rng.gen_range(0.0..step);
        let mut c = self.particles[0].weight;
        let mut i = 0;
        let mut out = Vec::with_capacity(n);
        for _ in 0..n {
            while r > c && i + 1 < self.particles.len() {
                i += 1;
                c += self.particles[i].weight;
            }
            r += step;
            let mut p = self.particles[i];
            p.weight = step;
            if inject > 0.0 && self.rng.gen_bool(inject) {
                p.pose = self.random_free_pose();
            } else if self.status != LocaliserStatus::Tracking {
                // Roughening while converging, so the cloud can still move
                // onto the true pose between the initial samples.
                p.pose.p += Vec2::new(
                    0.01 * gaussian(&mut self.rng),
                    0.01 * gaussian(&mut self.rng),
                );
                p.pose.yaw = wrap_angle(p.pose.yaw + 0.01 * gaussian(&mut self.rng));
            }
            out.push(p);
        }
        self.particles = out;
    }

    fn random_free_pose(&mut self) -> Pose2 {
        let (lo, hi) = self.map.bounds();
        for _ in 0..1000 {
            let p = Vec2::new(
                self.rng.gen_range(lo.x..=hi.x),
                self.rng.gen_range(lo.y..=hi.y),
            );
            if self.free(p) {
                let yaw = self
                    .rng
                    .gen_range(-std::f64::consts::PI..std::f64::consts::PI);
                return Pose2 { p, yaw };
            }
        }
        self.estimate
    }

    /// The weighted mean of the particles near the best one (so a few
    /// stray particles do not pull it), and the cloud's spread.
    fn estimate_pose(&mut self) {
        let Some(best) = self
            .particles
            .iter()
            .max_by(|a, b| a.weight.total_cmp(&b.weight))
            .map(|p| p.pose)
        else {
            return;
        };
        let (mut w, mut x, mut y, mut s, mut c) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for p in self.particles.iter().filter(|p| {
            p.pose.p.metric_distance(&best.p) < 0.5 && wrap_angle(p.pose.yaw - best.yaw).abs() < 0.5
        }) {
            w += p.weight;
            x += p.weight * p.pose.p.x;
            y += p.weight * p.pose.p.y;
            s += p.weight * p.pose.yaw.sin();
            c += p.weight * p.pose.yaw.cos();
        }
        if w <= 0.0 {
            return;
        }
        self.estimate = Pose2::new(x / w, y / w, s.atan2(c));
        // The spread over the whole cloud (weighted).
        let total: f64 = self.particles.iter().map(|p| p.weight).sum();
        let (mut vxy, mut vyaw) = (0.0, 0.0);
        for p in &self.particles {
            vxy += p.weight * p.pose.p.metric_distance(&self.estimate.p).powi(2);
            vyaw += p.weight * wrap_angle(p.pose.yaw - self.estimate.yaw).powi(2);
        }
        self.spread = ((vxy / total).sqrt(), (vyaw / total).sqrt());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn the_hospital_walls_close_into_two_loops_and_thick_walls_are_solid() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../maps");
        let map = Map::load(&dir.join("hospital-2019.json")).unwrap();
        assert_eq!(
            crate::walls::wall_loops(&map.walls).len(),
            2,
            "the outline and the inner block"
        );
        let loc = ParticlesLocaliser::new(ParticlesConfig::default(), &map, 1);
        let f = &loc.field;
        for (p, solid) in [
            (Vec2::new(5.0, 2.5), false), // the right room
            (Vec2::new(3.5, 3.0), false), // the hallway
            (Vec2::new(4.4, 3.0), true),  // inside the wall between them
            (Vec2::new(2.6, 3.0), true),  // inside the wall of the inner block
            (Vec2::new(2.1, 3.0), false), // room 0
            (Vec2::new(0.4, 3.6), true),  // inside cabinet 0
            (Vec2::new(7.0, 3.0), true),  // outside the building
        ] {
            assert_eq!(f.solid(p), solid, "{p:?}");
        }
    }
}
