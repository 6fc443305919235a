//! Hot swap of the localiser: the replacement starts beside the running one,
//! seeded with the current pose and a higher generation; once the pose
//! consumers follow it (its poses track), the old one is stopped. A
//! replacement that exits, or does not reach tracking before the deadline, is
//! killed and the old one kept.

use crate::set::{WorkerSpec, with_option, with_variant};
use crate::workers::Worker;
use pico_ipc_types::topics::roles;
use pico_ipc_types::{LiveGeneration, LocaliserStatus, Pose, localiser_name};
use std::path::PathBuf;
use std::process::Child;
use std::process::Command;
use std::time::{Duration, Instant};

/// How long a replacement has to reach tracking (it may first build its map
/// model, which takes seconds on a loaded machine).
pub const SWAP_DEADLINE: Duration = Duration::from_secs(30);

/// What the supervisor knows of the pose stream: the generation the
/// consumers follow, its newest tracking pose (to seed a replacement or a
/// restart from) and the highest generation seen.
#[derive(Debug, Clone, Default)]
pub struct PoseView {
    live: LiveGeneration,
    /// The newest followed pose.
    pub latest: Option<Pose>,
    /// The newest followed pose that was tracking.
    pub tracking: Option<Pose>,
    /// The highest generation any localiser has published.
    pub max_generation: u32,
}

impl PoseView {
    /// The variant of the newest followed pose (`?` before any).
    pub fn localiser(&self) -> &'static str {
        self.latest.map_or("?", |p| localiser_name(p.localiser_id))
    }

    /// Takes in one pose sample.
    pub fn observe(&mut self, p: &Pose) {
        self.max_generation = self.max_generation.max(p.generation);
        if self.live.follow(p) {
            self.latest = Some(*p);
            if p.status() == Ok(LocaliserStatus::Tracking) {
                self.tracking = Some(*p);
            }
        }
    }

    /// The generation the consumers follow.
    pub fn followed(&self) -> Option<u32> {
        self.live.generation()
    }

    /// The newest pose's localiser: its variant, generation and status
    /// (`None` before the first pose).
    pub fn latest(&self) -> Option<(&'static str, u32, &'static str)> {
        self.latest.map(|p| {
            (
                localiser_name(p.localiser_id),
                p.generation,
                match p.status() {
                    Ok(LocaliserStatus::Tracking) => "tracking",
                    Ok(LocaliserStatus::Initialising) => "initialising",
                    Ok(LocaliserStatus::Lost) => "lost",
                    Err(_) => "?",
                },
            )
        })
    }

    /// "corners, generation 1 (tracking)", for `pico status`.
    pub fn describe(&self) -> String {
        match self.latest() {
            Some((name, generation, status)) => {
                format!("{name}, generation {generation} ({status})")
            }
            None => "no pose yet".into(),
        }
    }

    /// The generation a restarted or replacement localiser gets.
    pub fn next_generation(&self) -> u32 {
        self.max_generation + 1
    }

    /// The arguments that start a localiser from `args` seeded with the
    /// newest tracking pose (if any) and the next generation.
    pub fn seeded_args(&self, args: &[String]) -> Vec<String> {
        let mut out = with_option(args, "--generation", &self.next_generation().to_string());
        if let Some(p) = self.tracking {
            out = with_option(
                &out,
                "--initial-pose",
                &format!("{:.4},{:.4},{:.5}", p.x_m, p.y_m, p.yaw_rad),
            );
            out = with_option(
                &out,
                "--initial-odometry",
                &format!("{:.5},{:.5},{:.6}", p.odom_x_m, p.odom_y_m, p.odom_yaw_rad),
            );
        }
        out
    }
}

/// A swap under way.
pub struct Swapping<R> {
    /// The variant being started.
    pub variant: String,
    /// The variant being replaced.
    pub from: String,
    /// The replacement's generation.
    pub generation: u32,
    /// The replacement process.
    pub child: Child,
    /// Its arguments, without the seed (what a later restart uses).
    pub args: Vec<String>,
    /// When it must track by.
    pub deadline: Instant,
    /// Whom to answer when it is over (`pico swap`), if anyone.
    pub reply_to: Option<R>,
}

/// How a swap under way stands.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SwapState {
    /// Still waiting for the replacement to track.
    Pending,
    /// The consumers follow the replacement.
    Done,
    /// The replacement failed; why.
    Failed(String),
}

impl<R> Swapping<R> {
    /// Checks the replacement against the pose stream at `now`.
    pub fn check(&mut self, view: &PoseView, now: Instant) -> SwapState {
        if let Ok(Some(status)) = self.child.try_wait() {
            return SwapState::Failed(format!(
                "the new localiser ({}) {} before it tracked",
                self.variant,
                match status.code() {
                    Some(c) => format!("exited with status {c}"),
                    None => "was killed".to_owned(),
                }
            ));
        }
        if view.followed() == Some(self.generation) {
            return SwapState::Done;
        }
        if now >= self.deadline {
            return SwapState::Failed(format!(
                "the new localiser ({}) did not reach tracking within {} s",
                self.variant,
                SWAP_DEADLINE.as_secs()
            ));
        }
        SwapState::Pending
    }
}

/// Starts the replacement localiser of a swap to `variant`, seeded with the
/// current pose and the next generation.
pub(crate) fn start_swap<R>(
    workers: &[Worker],
    view: &PoseView,
    variant: &str,
    now: Instant,
    command: &dyn Fn(&WorkerSpec, &PathBuf, &[String]) -> Command,
) -> Result<Swapping<R>, String> {
    let w = workers
        .iter()
        .find(|w| w.spec.role() == Some(roles::LOCALISER))
        .ok_or_else(|| "this set has no localiser".to_owned())?;
    if w.child.is_none() {
        return Err(format!("the localiser `{}` is not running", w.spec.name));
    }
    if view.tracking.is_none() {
        return Err("there is no tracked pose to seed the new localiser with".into());
    }
    let from = view.localiser().to_owned();
    let args = with_variant(&w.spec.args, variant);
    // Its map model may take seconds to build; it then starts from the live
    // pose of that moment rather than carry this seed on by odometry.
    let mut seeded = view.seeded_args(&args);
    seeded.push("--live-seed".into());
    let generation = view.next_generation();
    let child = command(&w.spec, &w.path, &seeded)
        .spawn()
        .map_err(|e| format!("cannot start {}: {e}", w.path.display()))?;
    tracing::info!(
        variant,
        generation,
        pid = child.id(),
        "swap: the new localiser starts"
    );
    Ok(Swapping {
        variant: variant.to_owned(),
        from,
        generation,
        child,
        args: with_option(&args, "--generation", &generation.to_string()),
        deadline: now + SWAP_DEADLINE,
        reply_to: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_replacement_is_seeded_with_the_newest_tracking_pose_and_the_next_generation() {
        let mut view = PoseView::default();
        let mut p = Pose::new(1.5, 2.25, 0.5, LocaliserStatus::Tracking);
        p.generation = 1;
        p.localiser_id = pico_ipc_types::LocaliserVariant::Corners.id();
        view.observe(&p);
        let args: Vec<String> = ["--variant", "corners", "--map", "m.json"]
            .map(String::from)
            .into();
        let out = view.seeded_args(&args);
        assert_eq!(
            out,
            [
                "--variant",
                "corners",
                "--map",
                "m.json",
                "--generation",
                "2",
                "--initial-pose",
                "1.5000,2.2500,0.50000",
                "--initial-odometry",
                "0.00000,0.00000,0.000000"
            ]
        );
        assert_eq!(view.describe(), "corners, generation 1 (tracking)");
    }
}
