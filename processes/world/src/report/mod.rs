//! The run report: what the referee decided about one run, as the simulator
//! writes it and `pico run`, `pico campaign` and the tests read it (JSON;
//! the keys are documented in `config/README.md` and stable, since other
//! tools read them). One type for writing and reading, so that a renamed key
//! breaks the build, not a figure.

pub mod compare;

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Outcome {
    /// The challenge was completed.
    Success,
    /// The challenge was failed (a rule broken, the mission gave up).
    Failed,
    /// The time limit passed.
    Timeout,
    /// The run was stopped from outside before it ended.
    Aborted,
}

impl Outcome {
    /// The report's word for it.
    pub fn word(self) -> &'static str {
        match self {
            Outcome::Success => "success",
            Outcome::Failed => "failed",
            Outcome::Timeout => "timeout",
            Outcome::Aborted => "aborted",
        }
    }
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.word())
    }
}

/// A bump: where and when the footprint touched something.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Bump {
    /// Tick of the contact.
    pub tick: u64,
    /// Sim time of the contact.
    pub t_s: f64,
    /// Where PICO was.
    pub x_m: f64,
    /// Where PICO was.
    pub y_m: f64,
}

/// A cabinet arrival PICO announced, and whether the referee accepted it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Claim {
    /// The cabinet announced.
    pub cabinet: u32,
    /// Tick of the announcement.
    pub tick: u64,
    /// Whether PICO was in the cabinet's front region, facing it.
    pub accepted: bool,
    /// Why not, when not.
    pub reason: String,
}

/// One thing the mission said: a state change (`from` → `to`: `text`) or an
/// announcement (`event` and `text`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Heard {
    /// Tick it was heard at.
    pub tick: u64,
    /// "transition", "say", "arrived", "finished" or "gave-up".
    pub event: String,
    /// The state left (transitions).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub from: String,
    /// The state entered (transitions).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub to: String,
    /// The reason, or what was said.
    pub text: String,
}

/// A hot swap of the localiser, as the pose stream shows it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Swap {
    /// Tick of the swap.
    pub tick: u64,
    /// Variant replaced.
    pub from: String,
    /// Variant started.
    pub to: String,
    /// Longest gap in the pose stream around the swap, ticks.
    pub gap_ticks: u64,
}

/// A hot swap of the localiser the supervisor tried (`pico run --swap-at`,
/// `pico swap localiser`, `--chaos swap`), and how it ended.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SwapAttempt {
    /// Tick of the base when it ended (or was refused).
    pub tick: u64,
    /// Variant running before.
    pub from: String,
    /// Variant asked for.
    pub to: String,
    /// How it ended.
    pub result: SwapResult,
    /// What happened: the generation started, or why it was refused or
    /// rolled back.
    pub text: String,
}

/// How a [`SwapAttempt`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SwapResult {
    /// The consumers follow the new localiser; the old one retired.
    Done,
    /// The new localiser failed; the old one was kept.
    RolledBack,
    /// Not started (no localiser running, no tracked pose to seed it, a
    /// swap already under way).
    Refused,
}

/// A fault `--chaos` injected.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ChaosAction {
    /// Tick of the base.
    pub tick: u64,
    /// The fault: `kill`, `hang`, `swap` or `kill-base`.
    pub kind: String,
    /// The worker it hit (empty when it hit none).
    pub worker: String,
    /// What was done.
    pub text: String,
}

/// Scan → command times: from the sim publishing a tick's scan to the base
/// command answering it arriving (wall clock, microseconds).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Latency {
    /// Ticks measured.
    pub n: usize,
    /// Median.
    pub median: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest.
    pub max: f64,
}

impl Latency {
    /// The figures of `samples` (sorted in place), or `None` without any.
    pub fn of(samples: &mut [f64]) -> Option<Self> {
        if samples.is_empty() {
            return None;
        }
        samples.sort_by(f64::total_cmp);
        let at = |q: f64| samples[((samples.len() - 1) as f64 * q).round() as usize];
        Some(Self {
            n: samples.len(),
            median: at(0.5),
            p99: at(0.99),
            max: at(1.0),
        })
    }
}

/// The run report. The simulator fills in the referee's part; `pico run`
/// adds what the supervisor saw (`restarts`, `alerts`, `swap_attempts`,
/// `chaos`, `recording`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Scenario name.
    pub scenario: String,
    /// Seed of the run.
    pub seed: u64,
    /// How the run ended.
    pub outcome: Outcome,
    /// Why.
    pub reason: String,
    /// Sim time at the end.
    pub sim_time_s: f64,
    /// Wall-clock duration of the run.
    pub wall_time_s: f64,
    /// Ticks simulated.
    pub ticks: u64,
    /// Ticks whose command did not arrive in time.
    pub late_ticks: u64,
    /// Number of contacts.
    pub bumps: usize,
    /// Where and when the contacts happened.
    pub bump_list: Vec<Bump>,
    /// Longest standstill.
    pub max_standstill_s: f64,
    /// Cabinets to visit.
    pub cabinets_ordered: Vec<u32>,
    /// Cabinets visited (accepted), in order.
    pub cabinets_visited: Vec<u32>,
    /// Every arrival PICO announced, with the referee's verdict.
    pub cabinet_claims: Vec<Claim>,
    /// Whether the finish line was crossed.
    pub escaped: bool,
    /// RMS position error of the published pose against the truth (null without a localiser).
    pub localisation_rms_m: Option<f64>,
    /// Largest position error.
    pub localisation_max_m: Option<f64>,
    /// Restarts per process (filled in by the supervisor).
    pub restarts: BTreeMap<String, u32>,
    /// Localiser generation changes the pose consumers followed, with the
    /// longest gap in the followed pose stream around each.
    pub swaps: Vec<Swap>,
    /// Every hot swap the supervisor tried, done, rolled back or refused
    /// (`pico run`).
    pub swap_attempts: Vec<SwapAttempt>,
    /// Everything the mission said (state changes with their reasons, what
    /// PICO said), with the tick.
    pub mission_log: Vec<Heard>,
    /// Scan → command latency of the run (null when no command answered a tick).
    pub command_latency_us: Option<Latency>,
    /// Where PICO started.
    pub start: [f64; 3],
    /// Where PICO ended.
    pub end: [f64; 3],
    /// Alerts the supervisor raised and escalations it carried out (`pico run`).
    pub alerts: Vec<String>,
    /// Faults injected by `--chaos` (`pico run`).
    pub chaos: Vec<ChaosAction>,
    /// Set when the run's recording is incomplete, with why (`pico run --record`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recording: Option<String>,
    /// What a generated hospital's `[generate]` drew for the seed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drawn: Option<crate::hospital::Drawn>,
}

/// The mission's definition of success: the challenge done, never a bump,
/// never still for more than 30 s.
pub fn met_the_mission(success: bool, bumps: u64, max_standstill_s: f64) -> bool {
    success && bumps == 0 && max_standstill_s <= crate::MAX_STANDSTILL_S
}

impl Report {
    /// The report less what the wall clock decides (the run's wall time,
    /// the scan → command latency, and the late ticks: the ticks a lockstep
    /// simulator went on without a command after a wall-clock timeout, which
    /// a loaded machine makes): what two runs of the same seed must agree
    /// on, everywhere reports are compared.
    #[must_use]
    pub fn without_wall_clock(mut self) -> Self {
        self.wall_time_s = 0.0;
        self.command_latency_us = None;
        self.late_ticks = 0;
        self
    }

    /// Whether the run met the mission's definition of success
    /// ([`met_the_mission`]).
    pub fn met_the_mission(&self) -> bool {
        met_the_mission(
            self.outcome == Outcome::Success,
            self.bumps as u64,
            self.max_standstill_s,
        )
    }

    /// A report for a run that produced none of its own (the simulator never
    /// wrote one): aborted, with `reason`.
    pub fn aborted(scenario: &str, seed: u64, reason: &str) -> Self {
        Self {
            scenario: scenario.to_owned(),
            seed,
            outcome: Outcome::Aborted,
            reason: reason.to_owned(),
            sim_time_s: 0.0,
            wall_time_s: 0.0,
            ticks: 0,
            late_ticks: 0,
            bumps: 0,
            bump_list: Vec::new(),
            max_standstill_s: 0.0,
            cabinets_ordered: Vec::new(),
            cabinets_visited: Vec::new(),
            cabinet_claims: Vec::new(),
            escaped: false,
            localisation_rms_m: None,
            localisation_max_m: None,
            restarts: BTreeMap::new(),
            swaps: Vec::new(),
            swap_attempts: Vec::new(),
            mission_log: Vec::new(),
            command_latency_us: None,
            start: [0.0; 3],
            end: [0.0; 3],
            alerts: Vec::new(),
            chaos: Vec::new(),
            recording: None,
            drawn: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_report_round_trips_and_the_mission_definition_counts_bumps() {
        let mut r = Report::aborted("s", 3, "why");
        r.outcome = Outcome::Success;
        let json = serde_json::to_string(&r).unwrap();
        assert!(json.contains("\"outcome\":\"success\""), "{json}");
        assert!(!json.contains("recording"), "{json}");
        let back: Report = serde_json::from_str(&json).unwrap();
        assert_eq!(back, r);
        assert!(r.met_the_mission());
        r.bumps = 1;
        assert!(!r.met_the_mission());
        r.bumps = 0;
        r.max_standstill_s = 30.5;
        assert!(!r.met_the_mission());
    }

    #[test]
    fn a_renamed_or_missing_key_is_an_error_not_a_zero() {
        let r = Report::aborted("s", 3, "why");
        let mut v = serde_json::to_value(&r).unwrap();
        v.as_object_mut().unwrap().remove("bumps");
        assert!(serde_json::from_value::<Report>(v).is_err());
    }
}
