//! Drive control, the seed's Control block ("Drivecontrol"): the only process
//! that commands the base.
//!
//! Each tick [`Drive::step`] turns the mission's target into a base command:
//!
//! - **target-based driving**: a map-frame goal is turned into PICO's frame
//!   (the seed's difference vector and inverse rotation) to decide how far to
//!   turn and where to aim; PICO turns towards a goal first, then drives,
//!   correcting its heading on the way;
//! - **S-curve** velocity changes on every axis ([`scurve`]);
//! - the **potential field** ([`field`]) pushes PICO away from anything close;
//! - **hard limits** whatever the input: 0.5 m/s, 1.2 rad/s, acceleration and
//!   jerk caps, and a stop when something is inside the footprint margin in
//!   the direction of motion. Targets with absurd numbers are refused and
//!   counted, never obeyed.
//! - **route following** ([`follow`]): a `Follow` target's points are driven
//!   as one motion, blending through them, translating and turning at once;
//! - what the laser **does not see**: the points near the footprint it
//!   turned away from ([`memory`]), the people who walked out of its view,
//!   where they would be now ([`ghosts`]), and with a known map its walls
//!   ([`known`]), judged by the stops as what it sees;
//! - the **recovery motion** ([`recovery`]): on an escalated standstill
//!   alert, or when the footprint stop has held every request back for
//!   `held-recovery-s`, a turn or a slow slide that is safe now.

mod config;
mod desired;
pub mod field;
pub mod follow;
pub mod ghosts;
mod held;
pub mod io;
pub mod known;
pub mod memory;
pub mod movers;
pub mod recovery;
pub mod scurve;
mod stops;
mod trail;

pub use config::DriveConfig;

use pico_ipc_types::{BaseCommand, Beam, DriveMode, DriveTarget, Pose, Track};
use pico_world::{Pose2, Vec2};
use scurve::SCurve;
use stops::{blocks, turn_blocked, turns_into};

/// Where the goal lies in PICO's frame: the seed's target-based driving.
pub fn goal_in_robot_frame(pose: &Pose, gx: f64, gy: f64) -> (f64, f64) {
    let local = Pose2::new(pose.x_m, pose.y_m, pose.yaw_rad).to_local(Vec2::new(gx, gy));
    (local.x, local.y)
}

/// What drive did this tick, for logs and tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StepNotes {
    /// The target was refused (absurd numbers).
    pub refused: bool,
    /// The footprint stop cut the translation.
    pub stopped: bool,
    /// A recovery motion is under way.
    pub recovering: bool,
    /// A recovery motion is due and none is safe.
    pub no_way: bool,
    /// A GoTo or Face goal is reached.
    pub arrived: bool,
    /// Halted, PICO steps aside for someone coming towards it.
    pub making_way: bool,
}

/// Drive's state.
#[derive(Debug, Clone)]
pub struct Drive {
    cfg: DriveConfig,
    vx: SCurve,
    vy: SCurve,
    wz: SCurve,
    /// Targets refused so far.
    pub refused: u64,
    /// The recovery motion under way, and until when.
    recovery: Option<(f64, recovery::Motion)>,
    recovery_pending: bool,
    /// Since when the footprint stop (or the base) has held back every
    /// request.
    held_since_s: Option<f64>,
    /// Where PICO was lately, and the command of the tick before.
    trail: trail::Trail,
    /// The recovery motion the base last refused (not chosen again).
    refused_motion: Option<recovery::Motion>,
    /// The moving things the tracker follows, robot frame, as this scan
    /// shows them.
    seen_movers: Vec<Track>,
    /// The same, each standing one that waits for PICO to make way with the
    /// walk it interrupted ([`movers::Intents`]).
    movers: Vec<Track>,
    /// What the movers did while they walked.
    intents: movers::Intents,
    /// Points near the footprint the laser no longer sees.
    memory: memory::NearMemory,
    /// People who walked out of the laser's view.
    ghosts: ghosts::Ghosts,
    /// The known map's walls, when drive has a map.
    known: Option<known::KnownWalls>,
    /// Since when every translation asked for has pointed where the laser
    /// does not look.
    unseen_since_s: Option<f64>,
}

/// How long drive holds back a translation towards what the laser does not
/// see before it takes it, slowly (the only way out), s.
const BLIND_AFTER_S: f64 = 2.0;
/// How long it then may, s.
const BLIND_FOR_S: f64 = 3.0;

/// The fewest usable laser points a scan must have for PICO to drive on
/// it: a room or a corridor anywhere within the laser's range gives
/// hundreds.
pub const MIN_SEEN_POINTS: usize = 20;

impl Drive {
    /// Drive at rest.
    pub fn new(cfg: DriveConfig) -> Self {
        let v = cfg.max_speed_mps.min(0.5);
        let w = cfg.max_turn_radps.min(1.2);
        Self {
            vx: SCurve::new(v, cfg.max_accel_mps2, cfg.max_jerk_mps3),
            vy: SCurve::new(v, cfg.max_accel_mps2, cfg.max_jerk_mps3),
            wz: SCurve::new(w, cfg.max_alpha_radps2, cfg.max_jerk_radps3),
            cfg,
            refused: 0,
            recovery: None,
            recovery_pending: false,
            held_since_s: None,
            trail: trail::Trail::default(),
            refused_motion: None,
            seen_movers: Vec::new(),
            movers: Vec::new(),
            intents: movers::Intents::default(),
            memory: memory::NearMemory::default(),
            ghosts: ghosts::Ghosts::default(),
            known: None,
            unseen_since_s: None,
        }
    }

    /// Drive with a known map: its walls and cabinets where the laser does
    /// not look are judged by the stops as what it sees ([`known`]).
    pub fn with_map(mut self, map: &pico_world::Map) -> Self {
        self.known = Some(known::KnownWalls::new(map));
        self
    }

    /// The tracks of this tick's scan: route following keeps clear of where
    /// the moving ones go.
    pub fn see_tracks(&mut self, tracks: &[Track]) {
        self.seen_movers.clear();
        self.seen_movers
            .extend(tracks.iter().filter(|t| t.moving != 0));
    }

    /// Whether a scan of `seen` usable points lets PICO see its way: fewer
    /// than [`MIN_SEEN_POINTS`] (an all-NaN laser, one blinded or broken) is
    /// no view of the footprint's way, and every stop above would judge the
    /// way free.
    pub fn can_see(seen: &[Beam]) -> bool {
        seen.len() >= MIN_SEEN_POINTS
    }

    /// PICO cannot see: zero velocity now, and the S-curves at rest, so that
    /// it starts again from a standstill once it sees. Any recovery motion
    /// under way is called off (it would be blind too).
    pub fn stop_now(&mut self) -> BaseCommand {
        for s in [&mut self.vx, &mut self.vy, &mut self.wz] {
            (s.v, s.a) = (0.0, 0.0);
        }
        self.recovery = None;
        BaseCommand::default()
    }

    /// The supervisor escalated a standstill: a recovery motion, as soon as
    /// one is safe.
    pub fn request_recovery(&mut self) {
        self.recovery_pending = true;
    }

    /// One tick: the command for the base given the mission's target, the pose
    /// (map frame, if any), the conditioned scan points and the sim time.
    pub fn step(
        &mut self,
        target: &DriveTarget,
        pose: Option<&Pose>,
        seen: &[Beam],
        t_s: f64,
        dt: f64,
    ) -> (BaseCommand, StepNotes) {
        let cfg = self.cfg.clone();
        let mut notes = StepNotes::default();
        let refused = self.trail.observe(pose, dt);
        if refused && let Some((_, m)) = self.recovery.take() {
            // The base did not move for the recovery motion: something the
            // laser does not see is in its way; another one.
            tracing::info!(?m, "the base refused the recovery motion; choosing another");
            self.refused_motion = Some(m);
            self.recovery_pending = true;
        }
        // The stops below judge what the laser sees, what it saw near the
        // footprint that is now behind it, the people who walked out of its
        // view, and the known map's walls where it does not look.
        let map_pose = pose.map(|p| Pose2::new(p.x_m, p.y_m, p.yaw_rad));
        let mut hidden = self.memory.update(map_pose, seen, &self.seen_movers, t_s);
        let view = self.memory.widest() - memory::EDGE_RAD;
        hidden.extend(self.ghosts.update(map_pose, &self.seen_movers, view, t_s));
        if let (Some(k), Some(p)) = (&self.known, map_pose) {
            hidden.extend(k.hidden(p, view));
        }
        let beams: std::borrow::Cow<'_, [Beam]> = if hidden.is_empty() {
            std::borrow::Cow::Borrowed(seen)
        } else {
            std::borrow::Cow::Owned([seen, &hidden].concat())
        };
        let beams = &*beams;
        self.movers = match pose {
            Some(p) => self.intents.foresee(&self.seen_movers, p.yaw_rad, t_s),
            None => self.seen_movers.clone(),
        };
        let sane = [target.x_m, target.y_m].iter().all(|v| v.abs() < 1e4)
            && (target.path_count as usize) <= pico_ipc_types::FOLLOW_POINTS
            && target.path().iter().flatten().all(|v| v.abs() < 1e4)
            && [
                target.vx_mps,
                target.vy_mps,
                target.wz_radps,
                target.max_speed_mps,
            ]
            .iter()
            .all(|v| v.abs() < 100.0)
            && target.mode().is_ok();
        let target = if sane {
            *target
        } else {
            self.refused += 1;
            notes.refused = true;
            DriveTarget::with_mode(DriveMode::Halt)
        };
        let (mut dx, mut dy, mut dw) = self.desired(&target, pose, beams, &mut notes);
        if let Some(r) = self.recover(beams, t_s, &mut notes) {
            (dx, dy, dw) = r;
        }
        // A recovery slide on both axes is sent as it was judged: at its
        // executable velocity at once (a step of at most twice the slide
        // speed, as a start from rest past static friction is a step), not
        // ramped axis by axis, which would bend it towards whichever axis
        // reaches its friction first, elsewhere than was judged safe. A
        // slide along one axis keeps its direction while it ramps, and is
        // ramped as any motion.
        let slide = match self.recovery {
            Some((_, recovery::Motion::Slide(x, y)))
                if notes.recovering && x != 0.0 && y != 0.0 =>
            {
                Some((x, y))
            }
            _ => None,
        };
        // A recovery motion moves PICO even where the mission halts it: the
        // 30-second rule holds whatever the mission asks.
        let mut halt = target.mode() == Ok(DriveMode::Halt) && !notes.recovering;
        // Halted, PICO still makes way for someone it stands in the way of:
        // not bumping into people comes before standing where it was told.
        if halt && let Some((ax, ay)) = movers::make_way(beams, &self.movers, cfg.view_rad) {
            halt = false;
            notes.making_way = true;
            (dx, dy, dw) = (ax, ay, 0.0);
        }
        let asked = (dx, dy, dw);
        let speed = dx.hypot(dy);
        if target.avoid != 0 && speed > 1e-3 && slide.is_none() && !notes.making_way {
            // The field steers PICO sideways, away from what is near; it does
            // not brake (the footprint stop and the approach speeds do), so
            // walls alongside, seen only ahead, cannot hold PICO back. A step
            // aside is not steered: it was chosen with room and in view, and
            // the one it makes way for would push it back, where the laser
            // does not look.
            let (fx, fy) =
                field::repulsion(seen, cfg.field_region_m, cfg.field_gain, cfg.field_max_mps);
            let (ux, uy) = (dx / speed, dy / speed);
            let along = fx as f64 * ux + fy as f64 * uy;
            dx += fx as f64 - along * ux;
            dy += fy as f64 - along * uy;
        }
        // Hard limits on the request.
        let speed = dx.hypot(dy);
        let lim = cfg.max_speed_mps.min(0.5);
        if speed > lim {
            dx *= lim / speed;
            dy *= lim / speed;
        }
        let dw = dw.clamp(-cfg.max_turn_radps.min(1.2), cfg.max_turn_radps.min(1.2));
        // Small commands would not overcome static friction: they are raised
        // to it here, before the stops below, so that what is checked is what
        // is sent.
        let lift = |v: f64, min: f64| {
            if v != 0.0 && v.abs() < min && v.abs() > 1e-3 {
                min.copysign(v)
            } else {
                v
            }
        };
        let (mut vx, mut vy, vw);
        if halt {
            self.vx.halt();
            self.vy.halt();
            self.wz.halt();
            (vx, vy, vw) = (0.0, 0.0, 0.0);
        } else if let Some((sx, sy)) = slide {
            (self.vx.v, self.vx.a, self.vy.v, self.vy.a) = (sx, 0.0, sy, 0.0);
            (vx, vy) = (sx, sy);
            vw = lift(self.wz.drive(0.0, dt), cfg.min_turn_radps);
        } else {
            vx = lift(self.vx.drive(dx, dt), cfg.min_speed_x_mps);
            vy = lift(self.vy.drive(dy, dt), cfg.min_speed_y_mps);
            vw = lift(self.wz.drive(dw, dt), cfg.min_turn_radps);
        }
        // Following a route, nor towards what the laser cannot see, behind
        // PICO: someone may have walked up there (route following turns to
        // look where it goes). A recovery motion (back along its trail), the
        // mission's own velocity (backing out the way it came) and a short
        // approach to a point (GoTo: docking, the point before a doorway,
        // within what PICO has just seen) may.
        // Held back so for [`BLIND_AFTER_S`], it may, slowly, for
        // [`BLIND_FOR_S`]: wedged in a passage facing away from its way out,
        // that way is the only one.
        if !notes.recovering
            && target.mode() == Ok(DriveMode::Follow)
            && stops::unseen_way(self.memory.widest(), cfg.view_rad, vx, vy)
        {
            let since = *self.unseen_since_s.get_or_insert(t_s);
            if t_s - since >= BLIND_AFTER_S + BLIND_FOR_S {
                self.unseen_since_s = Some(t_s);
            }
            if t_s - since < BLIND_AFTER_S {
                notes.stopped = true;
                (vx, vy) = (0.0, 0.0);
                self.vx.halt();
                self.vy.halt();
            } else {
                let v = vx.hypot(vy);
                if v > cfg.blind_mps {
                    (vx, vy) = (vx * cfg.blind_mps / v, vy * cfg.blind_mps / v);
                }
            }
        } else {
            self.unseen_since_s = None;
        }
        // The footprint stop: the motion may not bring anything closer than the
        // margin (sliding along a wall it is already near is fine). Only the
        // offending axis is stopped when the other alone is safe.
        if self.blocks(beams, vx, vy) {
            notes.stopped = true;
            if !self.blocks(beams, vx, 0.0) {
                vy = 0.0;
                self.vy.halt();
            } else if !self.blocks(beams, 0.0, vy) {
                vx = 0.0;
                self.vx.halt();
            } else {
                vx = 0.0;
                vy = 0.0;
                self.vx.halt();
                self.vy.halt();
            }
        }
        // Turning may not sweep a corner of the footprint into anything; when
        // it would, PICO first backs off from the nearest point, slowly (if
        // that way is in view).
        let vw = if vw != 0.0 && self.turn_blocked(beams, vw) {
            notes.stopped = true;
            self.wz.halt();
            if vx == 0.0
                && vy == 0.0
                && let Some(b) = beams.iter().min_by(|a, b| {
                    field::footprint_distance(a.x_m, a.y_m)
                        .total_cmp(&field::footprint_distance(b.x_m, b.y_m))
                })
            {
                let len = b.x_m.hypot(b.y_m).max(1e-6);
                let (ax, ay) = (
                    lift(
                        (-b.x_m / len) as f64 * cfg.back_off_mps,
                        cfg.min_speed_x_mps,
                    ),
                    lift(
                        (-b.y_m / len) as f64 * cfg.back_off_mps,
                        cfg.min_speed_y_mps,
                    ),
                );
                // Not where the laser does not look: someone may stand there.
                if !self.blocks(beams, ax, ay)
                    && !stops::unseen_way(self.memory.widest(), cfg.view_rad, ax, ay)
                {
                    (vx, vy) = (ax, ay);
                }
            }
            0.0
        } else if vw != 0.0
            && (vx != 0.0 || vy != 0.0)
            && turns_into(cfg.stop_margin_m, beams, (vx, vy, vw))
        {
            // Each alone is safe, together they are not (a corner swung into
            // a wall while sliding along it): the translation goes on.
            notes.stopped = true;
            self.wz.halt();
            0.0
        } else {
            vw
        };
        if !halt {
            self.watch_held(asked, (vx, vy, vw), (notes.stopped, refused), t_s);
        }
        self.trail.sent((vx, vy, vw));
        let cmd = BaseCommand {
            vx_mps: vx,
            vy_mps: vy,
            wz_radps: vw,
            ..Default::default()
        };
        (cmd, notes)
    }
}

impl Drive {
    /// Whether turning at `wz` for the next 0.3 s (at least 0.05 rad) would
    /// bring the footprint closer than the stop margin to anything seen, and
    /// closer than it is now.
    fn turn_blocked(&self, beams: &[Beam], wz: f64) -> bool {
        turn_blocked(self.cfg.stop_margin_m, beams, wz)
    }

    /// Whether moving at (vx, vy) would bring the footprint closer than the
    /// stop margin to anything seen.
    fn blocks(&self, beams: &[Beam], vx: f64, vy: f64) -> bool {
        blocks(self.cfg.stop_margin_m, beams, vx, vy)
    }
}

#[cfg(test)]
mod tests;
