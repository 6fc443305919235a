//! Two run reports compared key by key, less what the wall clock decides:
//! whether a change left a lockstep run as it was (`pico compare`,
//! `scripts/same-reports`).
//!
//! Reports are compared as JSON, so a report written before a key was added
//! still compares: a key only one of the two has counts as the same when
//! its value there is empty (`[]`, `{}`, `null`), and as a difference
//! otherwise.

use serde_json::Value;

/// The keys whose values the wall clock decides ([`super::Report::without_wall_clock`]).
pub const WALL_CLOCK_KEYS: [&str; 3] = ["wall_time_s", "command_latency_us", "late_ticks"];

/// The keys a run report always has: a JSON object without them is not one.
const IDENTITY_KEYS: [&str; 3] = ["scenario", "seed", "outcome"];

/// How two reports differ.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Differences {
    /// Keys both have, with different values.
    pub changed: Vec<String>,
    /// Keys only one has, with a value that is not empty.
    pub only_one: Vec<String>,
    /// Keys only one has, empty there (a key added or retired since).
    pub only_one_empty: Vec<String>,
}

impl Differences {
    /// Whether the two runs agree.
    pub fn same(&self) -> bool {
        self.changed.is_empty() && self.only_one.is_empty()
    }
}

/// Whether `v` is a run report (an object with its identity keys); the
/// error says what is missing.
pub fn check(v: &Value) -> Result<(), String> {
    let Some(o) = v.as_object() else {
        return Err("expected a JSON object".into());
    };
    match IDENTITY_KEYS.iter().find(|k| !o.contains_key(**k)) {
        Some(k) => Err(format!("missing field `{k}`")),
        None => Ok(()),
    }
}

fn empty(v: &Value) -> bool {
    match v {
        Value::Null => true,
        Value::Array(a) => a.is_empty(),
        Value::Object(o) => o.is_empty(),
        _ => false,
    }
}

/// `old` against `new`, both checked reports, less [`WALL_CLOCK_KEYS`].
pub fn differences(old: &Value, new: &Value) -> Differences {
    let mut d = Differences::default();
    let (Some(a), Some(b)) = (old.as_object(), new.as_object()) else {
        return d;
    };
    let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
    keys.sort();
    keys.dedup();
    for k in keys
        .into_iter()
        .filter(|k| !WALL_CLOCK_KEYS.contains(&k.as_str()))
    {
        match (a.get(k), b.get(k)) {
            (Some(x), Some(y)) if x != y => d.changed.push(k.clone()),
            (Some(_), Some(_)) => {}
            (Some(v), None) | (None, Some(v)) if empty(v) => d.only_one_empty.push(k.clone()),
            _ => d.only_one.push(k.clone()),
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::super::{Latency, Report};
    use super::*;

    fn report() -> Report {
        let mut r = Report::aborted("s", 3, "why");
        r.wall_time_s = 2.5;
        r.late_ticks = 4;
        r.command_latency_us = Latency::of(&mut [10.0, 20.0]);
        r
    }

    #[test]
    fn the_wall_clock_keys_are_the_ones_without_wall_clock_clears() {
        let r = report();
        let (with, without) = (
            serde_json::to_value(&r).unwrap(),
            serde_json::to_value(r.without_wall_clock()).unwrap(),
        );
        let cleared: Vec<&str> = with
            .as_object()
            .unwrap()
            .keys()
            .filter(|k| with[k.as_str()] != without[k.as_str()])
            .map(String::as_str)
            .collect();
        let mut keys = WALL_CLOCK_KEYS.to_vec();
        keys.sort_unstable();
        assert_eq!(cleared, keys);
    }

    #[test]
    fn reports_differ_in_their_outcome_not_in_their_wall_clock() {
        let a = serde_json::to_value(report()).unwrap();
        let mut r = report();
        r.wall_time_s = 99.0;
        r.late_ticks = 0;
        assert!(differences(&a, &serde_json::to_value(&r).unwrap()).same());
        r.bumps = 1;
        let d = differences(&a, &serde_json::to_value(&r).unwrap());
        assert_eq!(d.changed, ["bumps"]);
        assert!(!d.same());
    }

    #[test]
    fn a_key_one_report_lacks_is_the_same_only_when_empty_in_the_other() {
        let new = serde_json::to_value(report()).unwrap();
        let mut old = new.clone();
        old.as_object_mut().unwrap().remove("swap_attempts");
        let d = differences(&old, &new);
        assert!(d.same(), "{d:?}");
        assert_eq!(d.only_one_empty, ["swap_attempts"]);
        old.as_object_mut().unwrap().remove("scenario");
        assert_eq!(check(&old), Err("missing field `scenario`".into()));
        old["scenario"] = "s".into();
        let mut new = new;
        new["alerts"] = serde_json::json!(["restarting the whole set"]);
        old.as_object_mut().unwrap().remove("alerts");
        let d = differences(&old, &new);
        assert_eq!(d.only_one, ["alerts"]);
        assert!(!d.same());
        assert!(check(&serde_json::json!([1])).is_err());
    }
}
