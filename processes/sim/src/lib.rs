//! The simulator: PICO's base, laser range finder and odometry, and a referee.
//!
//! [`Sim`] is pure: it holds the world and advances it by one tick given a
//! base command; it draws every random number from the scenario's seed, so the
//! same scenario and seed give the same run, bit for bit. [`io`] runs it as a
//! process: it publishes exactly what a hardware bridge would (raw scan,
//! odometry), plus the ground truth and referee events that only the referee,
//! the tap and tests may read.

pub mod base;
pub mod clock;
pub mod io;
pub mod lidar;
pub mod mover;
pub mod referee;
pub mod report;
pub mod world;

use base::{Base, Twist};
use lidar::{BEAMS, Lidar};
use pico_ipc_types::{Header, MAX_PEOPLE, MissionState, Odometry, Pose, RawScan, SimTruth};
use pico_world::{NoiseModel, Pose2, Scenario, footprint};
use rand::distributions::{Bernoulli, Distribution, Uniform};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use referee::{Call, Contact, Referee};
use report::Report;
use world::SimWorld;

/// Ticks per simulated second (the LRF's rate): the set's clock.
pub const RATE_HZ: f64 = pico_ipc_types::TICK_HZ;

/// Why a simulation cannot start.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// No collision-free start pose exists in the start area.
    #[error("no start pose in the start area keeps 0.1 m from every wall and obstacle")]
    NoStartPose,
    /// A cabinet requested on the command line does not exist.
    #[error("cabinet {0} does not exist: the map has cabinets 0..{1}")]
    UnknownCabinet(u32, usize),
}

/// A random stream of its own for each purpose, so that e.g. more lidar noise
/// draws never shift the people's phases.
fn stream(seed: u64, purpose: u64) -> Pcg64 {
    Pcg64::seed_from_u64(
        seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ purpose.wrapping_mul(0xbf58_476d_1ce4_e5b9),
    )
}

/// The simulated robot and its world.
pub struct Sim {
    scenario: Scenario,
    world: SimWorld,
    base: Base,
    lidar: Lidar,
    pose: Pose2,
    start: Pose2,
    tick: u64,
    dt: f64,
    lidar_rng: Pcg64,
    odom_rng: Pcg64,
    ranges: Box<[f64; BEAMS]>,
    referee: Referee,
    trajectory: Vec<Pose2>,
    late_ticks: u64,
}

impl Sim {
    /// A simulation of `scenario` (its seed already applied); `cabinets`
    /// overrides the scenario's cabinet order.
    pub fn new(scenario: Scenario, cabinets: Option<Vec<u32>>) -> Result<Self, SimError> {
        let seed = scenario.seed;
        let ordered = cabinets.unwrap_or_else(|| scenario.cabinets.clone());
        if let Some(&c) = ordered
            .iter()
            .find(|&&c| c as usize >= scenario.map.cabinets.len())
        {
            return Err(SimError::UnknownCabinet(c, scenario.map.cabinets.len()));
        }
        let world = SimWorld::new(&scenario, &mut stream(seed, 1));
        let start = world
            .draw_start(&scenario.start, &mut stream(seed, 2))
            .ok_or(SimError::NoStartPose)?;
        let base = Base::new(scenario.noise, &mut stream(seed, 3));
        let referee = Referee::new(
            scenario.challenge,
            &scenario.map,
            ordered,
            scenario.finish,
            scenario.time_limit_s,
        );
        Ok(Self {
            world,
            base,
            lidar: Lidar::new(),
            pose: start,
            start,
            tick: 0,
            dt: 1.0 / RATE_HZ,
            lidar_rng: stream(seed, 4),
            odom_rng: stream(seed, 5),
            ranges: Box::new([0.0; BEAMS]),
            referee,
            trajectory: vec![start],
            late_ticks: 0,
            scenario,
        })
    }

    /// The current tick.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// The time step.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The true pose.
    pub fn pose(&self) -> Pose2 {
        self.pose
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The referee.
    pub fn referee(&self) -> &Referee {
        &self.referee
    }

    /// The world.
    pub fn world(&self) -> &SimWorld {
        &self.world
    }

    fn header(&self) -> Header {
        Header::at(self.tick, (self.tick as f64 * self.dt * 1e9).round() as u64)
    }

    /// The raw scan of the current tick, as the real PICO's framework gives it:
    /// uniform range noise, no-return beams near 0, dust close to the sensor.
    pub fn scan(&mut self, out: &mut RawScan) {
        let circles = self.world.circles();
        self.lidar.cast(
            self.pose,
            &self.world.segments(),
            &circles,
            &mut self.ranges,
        );
        let n: NoiseModel = self.scenario.noise;
        *out = RawScan::new(self.header());
        out.count = BEAMS as u32;
        let rng = &mut self.lidar_rng;
        // Built once a scan, they draw what `gen_range(-r..=r)` and
        // `gen_bool(p)` draw, number for number.
        let noise_of = (n.range_noise_m > 0.0)
            .then(|| Uniform::new_inclusive(-n.range_noise_m, n.range_noise_m));
        let dust = (n.dust_rate > 0.0)
            .then(|| n.dust_rate.min(1.0))
            .and_then(|p| Bernoulli::new(p).ok());
        for (r, &exact) in out.ranges_m.iter_mut().zip(self.ranges.iter()) {
            let noise = noise_of.as_ref().map_or(0.0, |u| u.sample(rng));
            let reading = if !exact.is_finite() || exact > n.max_return_m {
                // No return: the real framework reports about 0.
                if n.range_noise_m > 0.0 {
                    rng.gen_range(0.0..0.004)
                } else {
                    0.0
                }
            } else {
                (exact + noise).max(0.0)
            };
            *r = if let Some(d) = &dust
                && d.sample(rng)
            {
                rng.gen_range(0.01..n.dust_max_m.max(0.011)) as f32
            } else {
                reading as f32
            };
        }
    }

    /// Odometry of the current tick.
    pub fn odometry(&self) -> Odometry {
        let o = self.base.odometry;
        Odometry {
            header: self.header(),
            x_m: o.p.x,
            y_m: o.p.y,
            yaw_rad: o.yaw,
        }
    }

    /// Ground truth of the current tick.
    pub fn truth(&self) -> SimTruth {
        let v = self.base.velocity;
        let mut t = SimTruth {
            header: self.header(),
            x_m: self.pose.p.x,
            y_m: self.pose.p.y,
            yaw_rad: self.pose.yaw,
            vx_mps: v.vx as f32,
            vy_mps: v.vy as f32,
            wz_radps: v.wz as f32,
            ..Default::default()
        };
        // The movers count as people here (the contract has no movers).
        let walkers = self.world.walkers.iter().map(|w| w.position());
        let movers = self.world.movers.iter().map(|m| m.pose().p);
        for (i, p) in walkers.chain(movers).take(MAX_PEOPLE).enumerate() {
            t.people[i] = [p.x as f32, p.y as f32];
            t.people_count = i as u32 + 1;
        }
        t
    }

    /// The movers' poses `[x, y, yaw]`, for the trace.
    pub fn movers(&self) -> Vec<[f64; 3]> {
        self.world
            .movers
            .iter()
            .map(|m| {
                let p = m.pose();
                [p.p.x, p.p.y, p.yaw]
            })
            .collect()
    }

    /// People's positions, for the trace.
    pub fn people(&self) -> Vec<[f64; 2]> {
        self.world
            .walkers
            .iter()
            .map(|w| {
                let p = w.position();
                [p.x, p.y]
            })
            .collect()
    }

    /// Counts a tick whose command did not arrive in time.
    pub fn count_late(&mut self) {
        self.late_ticks += 1;
    }

    /// Advances one tick. `command` is the newest command with the tick it
    /// answers; one older than the base's 0.2 s watchdog is ignored and the
    /// base brakes to a stop.
    pub fn advance(&mut self, command: Option<(u64, Twist)>) -> Vec<Call> {
        let fresh = command.and_then(|(tick, twist)| {
            let age_s = self.tick.saturating_sub(tick) as f64 * self.dt;
            (age_s <= base::COMMAND_TIMEOUT_S + 1e-9).then_some(twist)
        });
        let v = self.base.next_velocity(fresh, self.dt);
        let before = self.pose;
        let candidate = Base::integrate(before, v, self.dt);
        let blocked = self.world.touches(&footprint(candidate));
        let (after, v) = if blocked {
            (before, Twist::default())
        } else {
            (candidate, v)
        };
        let mut margin = footprint(after);
        margin.half_x += 0.02;
        margin.half_y += 0.02;
        let contact = Contact {
            blocked,
            near: self.world.touches(&margin),
        };
        self.base.commit(v, self.dt, &mut self.odom_rng);
        self.pose = after;
        self.world.step_walkers(self.dt, &footprint(after));
        self.world.step_movers(self.dt, &footprint(after));
        self.tick += 1;
        self.trajectory.push(after);
        let t_s = self.tick as f64 * self.dt;
        self.referee.on_tick(
            self.tick,
            t_s,
            self.dt,
            before,
            after,
            v.vx.hypot(v.vy),
            v.wz,
            contact,
        )
    }

    /// Hears what the mission says.
    pub fn announce(&mut self, msg: &MissionState) -> Vec<Call> {
        self.referee.on_announce(self.tick, self.pose, msg)
    }

    /// Hears a localiser's pose: the referee follows the generation the
    /// consumers follow and scores it against the truth (same tick only).
    pub fn pose_heard(&mut self, p: &Pose) {
        self.referee.on_pose(self.tick, self.pose, p);
    }

    /// Ends the run from outside.
    pub fn abort(&mut self, reason: &str) {
        self.referee.abort(reason);
    }

    /// Whether the referee has ended the run.
    pub fn ended(&self) -> bool {
        self.referee.outcome().is_some()
    }

    /// The run report.
    pub fn report(&self, wall_time_s: f64) -> Report {
        report::build(
            &self.scenario,
            &self.referee,
            self.tick,
            self.dt,
            self.late_ticks,
            wall_time_s,
            self.start,
            self.pose,
        )
    }

    /// The SVG picture of the run.
    pub fn picture(&self) -> String {
        report::svg(&self.scenario, &self.world, &self.referee, &self.trajectory)
    }
}
