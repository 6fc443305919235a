//! Variant `corners`: the seed's position estimation.
//!
//! Each scan, the corners detection found (robot frame) are put into the map
//! frame from the pose odometry predicts. For every heading in a sweep around
//! the predicted one (±0.3 rad in 0.01 rad steps), each corner is matched to
//! its nearest map corner, and the heading whose errors have the *lowest
//! variance* wins: at the right heading every corner is off by the same
//! amount — the error of the predicted position. The position is then
//! corrected by the mean of the consistent errors, the outliers (corners of
//! obstacles, people, closed doors) thrown out. A result too far from the
//! prediction is rejected; after several rejections in a row the sweep widens
//! towards ±π, which is also how the localiser starts (position roughly known
//! from the start area, heading unknown). Between corrections, odometry
//! carries the pose.
//!
//! Two refinements over the seed, both measured in the tests: the winning
//! heading is refined by a least-squares fit of the inlier pairs (the sweep's
//! 0.01 rad steps stay the search), and a correction is blended into the
//! prediction rather than replacing it, so one noisy scan moves the pose
//! only part of the way.

use crate::walls::{self, WallFit};
use nearest::CornerIndex;
use pico_ipc_types::LocaliserStatus;
use pico_world::{Map, Pose2, Vec2, wrap_angle};

mod config;
mod nearest;
mod start;
mod sweep;
pub use config::CornersConfig;

/// Odometry steps below these between two scans are PICO standing still
/// (the slowest command drive sends moves it more in a tick).
const STILL_STEP_M: f64 = 5e-4;
const STILL_STEP_RAD: f64 = 5e-4;

/// The corners of the map: every vertex of its walls and cabinets.
pub fn map_corners(map: &Map) -> Vec<Vec2> {
    let mut out: Vec<Vec2> = Vec::new();
    let segments = map
        .walls
        .iter()
        .chain(map.cabinets.iter().flat_map(|c| c.sides.iter()));
    for s in segments {
        for p in [s.a, s.b] {
            if out.iter().all(|q| q.metric_distance(&p) > 0.01) {
                out.push(p);
            }
        }
    }
    out
}

/// A corrected pose from one scan, before the plausibility check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fix {
    /// The measured pose.
    pub pose: Pose2,
    /// Consistent corners behind it.
    pub inliers: usize,
    /// Corners used.
    pub used: usize,
}

/// What a scan did to the estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Update {
    /// A correction was applied.
    Corrected(Fix),
    /// Too few corners: the walls alone corrected the pose (`constrained`:
    /// in every direction; else heading and sideways only, as in a corridor).
    Walls {
        /// The pose the walls give.
        pose: Pose2,
        /// Whether the walls pin the position in both directions.
        constrained: bool,
    },
    /// A fix was found but judged implausible and thrown away.
    Rejected(Fix),
    /// Too few corners matched.
    TooFew,
}

/// What one scan shows the localiser, robot frame.
#[derive(Debug, Clone, Copy, Default)]
pub struct Seen<'a> {
    /// Corners.
    pub corners: &'a [Vec2],
    /// Walls, as end points.
    pub walls: &'a [(Vec2, Vec2)],
    /// The points the laser's beams ended on (none: the see-through check
    /// of a wide fix is skipped).
    pub beams: &'a [Vec2],
}

/// A wide fix is believed only when at most this share of the scan's points
/// lie beyond a map wall from it ([`CornersLocaliser::through_walls`]).
const THROUGH_WALLS_MAX: f64 = 0.02;
/// A wide fix is trusted once PICO has turned this far with it and it
/// explained every view on the way (the laser's field of view and half a
/// turn cover the whole room): a room's corners can match turned half
/// round, and only the view of its doorway tells the two apart, rad.
const LOOK_AROUND_RAD: f64 = std::f64::consts::PI;

/// The `corners` localiser's state.
#[derive(Debug, Clone)]
pub struct CornersLocaliser {
    cfg: CornersConfig,
    corners: CornerIndex,
    walls: Vec<walls::MapWall>,
    /// What the laser cannot see through: the map's walls and cabinets.
    solids: walls::Solids,
    /// More positions the start search tries when none is found from the
    /// guess: a grid over the map's start area.
    starts: Vec<Vec2>,
    pose: Pose2,
    status: LocaliserStatus,
    last_odometry: Option<Pose2>,
    misses: u32,
    rejections: u32,
    fixes: u32,
    /// Scans since the pose was lost.
    lost_for: u32,
    /// Metres driven since the last correction (grows the uncertainty).
    driven_m: f64,
    /// Radians turned since the last correction.
    turned_rad: f64,
    /// Radians turned since the wide search's current candidate was first
    /// found.
    looked_rad: f64,
    /// Whether odometry moved PICO since the last scan.
    moved_since_scan: bool,
}

impl CornersLocaliser {
    /// A localiser on `map` that starts searching widely around `guess` (the
    /// start area's centre, heading unknown).
    pub fn new(cfg: CornersConfig, map: &Map, guess: Vec2) -> Self {
        // Cells as wide as the widest gate a lookup uses.
        let corners = CornerIndex::new(map_corners(map), cfg.gate_m.max(cfg.wide_gate_m));
        Self {
            cfg,
            corners,
            walls: walls::map_walls_facing(map),
            solids: walls::Solids::of(map),
            starts: start::grid(&map.start_area),
            pose: Pose2 { p: guess, yaw: 0.0 },
            status: LocaliserStatus::Initialising,
            last_odometry: None,
            misses: 0,
            rejections: 0,
            fixes: 0,
            lost_for: 0,
            driven_m: 0.0,
            turned_rad: 0.0,
            looked_rad: 0.0,
            moved_since_scan: false,
        }
    }

    /// The start guess for `map`: the centre of its start area, or of the map.
    pub fn start_guess(map: &Map) -> Vec2 {
        let pts: &[Vec2] = &map.start_area;
        if pts.is_empty() {
            let (lo, hi) = map.bounds();
            (lo + hi) * 0.5
        } else {
            pts.iter().fold(Vec2::default(), |a, &p| a + p) * (1.0 / pts.len() as f64)
        }
    }

    /// Re-seeds the estimate (from `mission/initial-pose`): a known heading
    /// resumes tracking at once, an unknown one searches widely.
    pub fn reset(&mut self, p: Vec2, yaw: Option<f64>) {
        self.pose = Pose2 {
            p,
            yaw: yaw.unwrap_or(self.pose.yaw),
        };
        self.misses = 0;
        self.rejections = 0;
        self.fixes = 0;
        self.driven_m = 0.0;
        self.turned_rad = 0.0;
        // Re-seeded: the search is around the given place only.
        self.starts.clear();
        self.status = match yaw {
            Some(_) => LocaliserStatus::Tracking,
            None => LocaliserStatus::Initialising,
        };
    }

    /// The current estimate and its status.
    pub fn pose(&self) -> (Pose2, LocaliserStatus) {
        (self.pose, self.status)
    }

    /// One-sigma position uncertainty: a few centimetres when corrected, plus
    /// 5 % of the distance driven since.
    pub fn xy_std_m(&self) -> f64 {
        0.02 + 0.05 * self.driven_m
    }

    /// One-sigma heading uncertainty: a hundredth of a radian when
    /// corrected, plus 2 % of the turn and 0.01 rad per metre driven since
    /// (odometry's heading drifts with both).
    pub fn yaw_std_rad(&self) -> f64 {
        0.01 + 0.02 * self.turned_rad + 0.01 * self.driven_m
    }

    /// Takes `odometry` as the odometry pose the estimate stands at (after a
    /// seed from another localiser's pose).
    pub fn set_odometry_origin(&mut self, odometry: Pose2) {
        self.last_odometry = Some(odometry);
    }

    /// Carries the pose by the odometry's motion since the last call
    /// (`odometry` is the odometry pose in its own frame).
    pub fn odometry(&mut self, odometry: Pose2) {
        if let Some(prev) = self.last_odometry {
            let step = prev.delta_to(&odometry);
            self.pose = self.pose * step;
            self.driven_m += step.p.norm();
            self.turned_rad += step.yaw.abs();
            self.looked_rad += step.yaw.abs();
            self.moved_since_scan |=
                step.p.norm() > STILL_STEP_M || step.yaw.abs() > STILL_STEP_RAD;
        }
        self.last_odometry = Some(odometry);
    }

    fn searching(&self) -> bool {
        self.status != LocaliserStatus::Tracking
    }

    /// How wide the heading sweep is now: the configured one while tracking,
    /// doubling with every `widen_after` misses in a row, ±π when searching.
    fn sweep(&self) -> f64 {
        // Lost, odometry still carries a rough pose: search near it first.
        if self.status == LocaliserStatus::Lost && self.lost_for < self.cfg.lost_after {
            return 2.0 * self.cfg.sweep_rad;
        }
        if self.searching() {
            return std::f64::consts::PI;
        }
        let doublings = (self.misses / self.cfg.widen_after.max(1)).min(4);
        (self.cfg.sweep_rad * f64::from(1u32 << doublings)).min(std::f64::consts::PI)
    }

    fn gate(&self) -> f64 {
        if self.searching() || self.misses >= self.cfg.widen_after {
            self.cfg.wide_gate_m
        } else {
            self.cfg.gate_m
        }
    }

    /// Corrects the estimate with what one scan shows.
    pub fn update(&mut self, seen: Seen<'_>) -> Update {
        let corners: Vec<Vec2> = seen
            .corners
            .iter()
            .copied()
            .filter(|c| c.norm() <= self.cfg.max_range_m)
            .collect();
        let wide = self.searching();
        if self.status == LocaliserStatus::Lost {
            self.lost_for = self.lost_for.saturating_add(1);
        }
        if wide && self.fixes > 0 && self.through_walls(seen.beams, self.pose) > THROUGH_WALLS_MAX {
            // The search's candidate does not explain this view: the laser
            // sees through a wall from it.
            self.fixes = 0;
        }
        let mut fix = if self.status == LocaliserStatus::Initialising {
            self.start_fix(&corners, seen.beams)
        } else {
            self.locate(&corners, self.pose, self.sweep(), self.gate())
        };
        if wide {
            // Searching: iterate from the first fix with the tracking sweep,
            // so a position guess off by decimetres settles.
            for _ in 0..2 {
                let Some(f) = fix else { break };
                fix = self
                    .locate(&corners, f.pose, self.cfg.sweep_rad, self.cfg.gate_m)
                    .or(fix);
            }
        }
        // The walls check a corner fix and refine it.
        let no_walls: &[(Vec2, Vec2)] = &[];
        let seen_walls = if self.cfg.use_walls {
            seen.walls
        } else {
            no_walls
        };
        let checked = fix.map(|f| {
            let wf = walls::fit(&self.walls, seen_walls, f.pose);
            let agrees = walls_agree(&wf, if wide { 0.6 } else { 0.5 });
            let refined = if wf.matched >= 1
                && wf.pose.p.metric_distance(&f.pose.p) < 0.1
                && wrap_angle(wf.pose.yaw - f.pose.yaw).abs() < 0.05
            {
                Fix { pose: wf.pose, ..f }
            } else {
                f
            };
            (refined, agrees)
        });
        // Lost, odometry has still carried the pose: a fix close to it is
        // judged as while tracking (twice the bounds), a far one as a wide fix.
        let lost = self.status == LocaliserStatus::Lost;
        let bounds = if lost { 2.0 } else { 1.0 };
        let near = |f: &Fix| {
            f.pose.p.metric_distance(&self.pose.p) <= bounds * self.cfg.max_jump_m
                && wrap_angle(f.pose.yaw - self.pose.yaw).abs() <= bounds * self.cfg.max_turn_rad
        };
        let mut vouched = false;
        let update = match checked {
            None if !wide => {
                // No corner fix: the walls alone, from the prediction.
                let wf = walls::fit(&self.walls, seen_walls, self.pose);
                let near_walls = wf.pose.p.metric_distance(&self.pose.p) <= self.cfg.max_jump_m
                    && wrap_angle(wf.pose.yaw - self.pose.yaw).abs() <= self.cfg.max_turn_rad;
                if wf.matched >= 2 && walls_agree(&wf, 0.5) && near_walls {
                    Update::Walls {
                        pose: wf.pose,
                        constrained: wf.constrained,
                    }
                } else {
                    Update::TooFew
                }
            }
            None => Update::TooFew,
            Some((f, false)) => Update::Rejected(f),
            Some((f, true)) if !wide || lost => {
                if near(&f) {
                    // (Lost: the prediction vouches for it.)
                    vouched = lost;
                    Update::Corrected(f)
                } else if lost && self.wide_enough(&f, seen.beams) {
                    Update::Corrected(f)
                } else {
                    Update::Rejected(f)
                }
            }
            Some((f, true)) => {
                if self.wide_enough(&f, seen.beams) {
                    Update::Corrected(f)
                } else {
                    Update::Rejected(f)
                }
            }
        };
        self.apply(update, wide, vouched);
        update
    }

    /// Moves the estimate `gain` of the way to `to`.
    fn blend(&mut self, to: Pose2) {
        let g = self.cfg.gain;
        let dyaw = wrap_angle(to.yaw - self.pose.yaw);
        self.pose = Pose2 {
            p: self.pose.p + (to.p - self.pose.p) * g,
            yaw: wrap_angle(self.pose.yaw + g * dyaw),
        };
    }

    /// Whether a fix found by a wide search is strong enough to believe:
    /// enough consistent corners, and the laser does not see through a map
    /// wall from it (a room's corners match turned half round, too; its
    /// doorway then does not).
    fn wide_enough(&self, f: &Fix, beams: &[Vec2]) -> bool {
        f.inliers >= self.cfg.min_inliers_wide
            && 2 * f.inliers >= f.used
            && self.through_walls(beams, f.pose) <= THROUGH_WALLS_MAX
    }

    /// The share of the scan's points (robot frame) that, seen from `pose`,
    /// lie beyond a wall or cabinet of the map ([`walls::Solids::seen_through`]).
    pub fn through_walls(&self, beams: &[Vec2], pose: Pose2) -> f64 {
        self.solids.seen_through(beams, pose)
    }

    /// Applies what a scan did; `vouched`: a wide fix agrees with the
    /// prediction odometry carried (lost only a moment ago).
    fn apply(&mut self, update: Update, wide: bool, vouched: bool) {
        let moved_now = std::mem::take(&mut self.moved_since_scan);
        match update {
            Update::Corrected(f) if wide => {
                // A wide fix must repeat before it is trusted.
                let consistent = self.fixes == 0
                    || (f.pose.p.metric_distance(&self.pose.p) < 0.1
                        && wrap_angle(f.pose.yaw - self.pose.yaw).abs() < 0.1);
                if !consistent || self.fixes == 0 {
                    self.looked_rad = 0.0;
                }
                self.fixes = if consistent { self.fixes + 1 } else { 1 };
                self.pose = f.pose;
                self.misses = 0;
                self.rejections = 0;
                self.driven_m = 0.0;
                self.turned_rad = 0.0;
                if self.fixes >= self.cfg.fixes_to_track
                    && (vouched || self.looked_rad >= LOOK_AROUND_RAD)
                {
                    self.status = LocaliserStatus::Tracking;
                    self.lost_for = 0;
                }
            }
            Update::Corrected(f) => {
                self.blend(f.pose);
                let g = self.cfg.gain;
                self.misses = 0;
                self.rejections = 0;
                self.driven_m *= 1.0 - g;
                self.turned_rad = 0.0;
            }
            Update::Walls { pose, constrained } => {
                self.blend(pose);
                self.turned_rad = 0.0;
                self.rejections = 0;
                if constrained {
                    self.misses = 0;
                    self.driven_m *= 1.0 - self.cfg.gain;
                }
            }
            Update::Rejected(_) | Update::TooFew => {
                self.misses = self.misses.saturating_add(1);
                if matches!(update, Update::Rejected(_)) {
                    // Standing still, the prediction cannot have gone wrong
                    // since the scan before: what disagrees is what PICO
                    // looks at (a box's face taken for a wall), not where it
                    // is. Only rejections on the move count towards Lost.
                    if moved_now {
                        self.rejections = self.rejections.saturating_add(1);
                    }
                } else {
                    self.rejections = 0;
                }
                let moved = self.driven_m >= self.cfg.lost_motion_m
                    || self.turned_rad >= self.cfg.lost_turn_rad;
                if wide {
                    // Searching: a scan without a fix is no evidence against
                    // the candidate (the see-through check in `update` is).
                } else if (self.misses >= self.cfg.lost_after && moved)
                    || self.rejections >= self.cfg.lost_after
                {
                    self.status = LocaliserStatus::Lost;
                    self.fixes = 0;
                }
            }
        }
    }
}

/// Whether at least `share` of the long walls seen lie on map walls (always
/// true when fewer than two long walls are seen).
fn walls_agree(wf: &WallFit, share: f64) -> bool {
    wf.long < 2 || wf.matched as f64 >= share * wf.long as f64
}

#[cfg(test)]
mod tests;
