//! One run's line in a campaign's results file, and how the run ended.

use pico_world::report::{Outcome, Report, met_the_mission};
use serde::{Deserialize, Serialize};

/// How a run of a campaign ended: the report's [`Outcome`], or no report.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RunOutcome {
    /// The challenge was completed.
    Success,
    /// The challenge was failed.
    Failed,
    /// The time limit passed.
    Timeout,
    /// The run was stopped from outside.
    Aborted,
    /// The run left no report (it could not start, or crashed).
    #[default]
    Error,
}

impl From<Outcome> for RunOutcome {
    fn from(o: Outcome) -> Self {
        match o {
            Outcome::Success => Self::Success,
            Outcome::Failed => Self::Failed,
            Outcome::Timeout => Self::Timeout,
            Outcome::Aborted => Self::Aborted,
        }
    }
}

impl std::fmt::Display for RunOutcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Success => "success",
            Self::Failed => "failed",
            Self::Timeout => "timeout",
            Self::Aborted => "aborted",
            Self::Error => "error",
        })
    }
}

/// One run's line in the results file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RunLine {
    /// The seed.
    pub seed: u64,
    /// How it ended.
    pub outcome: RunOutcome,
    /// Why.
    pub reason: String,
    /// Contacts.
    pub bumps: u64,
    /// The longest standstill.
    pub max_standstill_s: f64,
    /// Sim time at the end.
    pub sim_time_s: f64,
    /// Wall time of the run.
    pub wall_time_s: f64,
    /// RMS localisation error.
    pub localisation_rms_m: Option<f64>,
    /// Largest localisation error.
    pub localisation_max_m: Option<f64>,
    /// Worker restarts, all workers.
    pub restarts: u64,
    /// Hot swaps.
    pub swaps: u64,
    /// Chaos actions carried out.
    pub chaos: u64,
    /// The kept picture (failed runs).
    pub picture: Option<String>,
    /// Where PICO ended: x, y (m), yaw (rad).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub end: Option<[f64; 3]>,
    /// The build that ran it ([`build_id`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub build: Option<String>,
    /// The scenario and the flags it ran with ([`flags`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flags: Option<String>,
}

impl RunLine {
    pub(super) fn from_report(seed: u64, r: &Report, picture: Option<String>) -> Self {
        Self {
            seed,
            outcome: r.outcome.into(),
            reason: r.reason.clone(),
            bumps: r.bumps as u64,
            max_standstill_s: r.max_standstill_s,
            sim_time_s: r.sim_time_s,
            wall_time_s: r.wall_time_s,
            localisation_rms_m: r.localisation_rms_m,
            localisation_max_m: r.localisation_max_m,
            restarts: r.restarts.values().map(|&n| u64::from(n)).sum(),
            swaps: r.swaps.len() as u64,
            chaos: r.chaos.len() as u64,
            picture,
            end: Some(r.end),
            ..Self::default()
        }
    }

    /// Whether the run met the mission: success, no bump, never still for
    /// more than 30 s (what the campaign's headline counts).
    pub fn met_the_mission(&self) -> bool {
        met_the_mission(
            self.outcome == RunOutcome::Success,
            self.bumps,
            self.max_standstill_s,
        )
    }

    pub(super) fn error(seed: u64, why: String) -> Self {
        Self {
            seed,
            outcome: RunOutcome::Error,
            reason: why,
            ..Self::default()
        }
    }
}
