//! The escape room end to end: the whole process set under the supervisor in
//! lockstep (issue 6).
#![allow(clippy::unwrap_used, clippy::expect_used)] // failed expectations are failed tests

use pico_tests::{fresh_instance, pico, run_scenario, workspace};
use pico_world::report::{Outcome, Report};

/// Runs `pico run` on a scenario and returns the report.
fn run(scenario: &str, extra: &[&str]) -> Report {
    run_scenario(scenario, extra).report
}

fn assert_escaped(r: &Report, what: &str) {
    assert_eq!(r.outcome, Outcome::Success, "{what}: {r:#?}");
    assert_eq!(r.bumps, 0, "{what}: {r:#?}");
    assert!(r.max_standstill_s < 30.0, "{what}");
    assert_eq!(r.late_ticks, 0, "{what}: lockstep answered every tick");
}

#[test]
fn pico_escapes_the_2019_room_and_says_what_it_does() {
    let dir = pico_tests::scratch();
    let instance = fresh_instance("esc-talk");
    let report = dir.join("talk.json");
    let path = workspace().join("config/scenarios/escape-2019.toml");
    let (code, out, _) = pico(&[
        "run",
        path.to_str().unwrap(),
        "--instance",
        &instance,
        "--report",
        report.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{out}");
    assert!(out.contains("PICO says: I see the exit"), "{out}");
    assert!(
        out.contains("state Scan → ToDoor: a doorway gap was seen"),
        "{out}"
    );
    assert!(out.contains("state ToDoor → Through"), "{out}");
    assert!(out.contains("referee: finish line crossed"), "{out}");
    assert!(out.contains("outcome: success"), "{out}");
    let r: Report = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_escaped(&r, "escape-2019");
}

#[test]
fn pico_escapes_random_rooms_seeds_1_to_10() {
    for seed in 1..=10 {
        let s = seed.to_string();
        let r = run("escape-random.toml", &["--seed", &s]);
        assert_escaped(&r, &format!("escape-random seed {seed}"));
    }
}

#[test]
fn pico_escapes_the_narrow_room() {
    let r = run("escape-narrow.toml", &[]);
    assert_escaped(&r, "escape-narrow");
}

#[test]
fn the_wall_follower_alone_escapes_too() {
    let r = run("escape-2019.toml", &["--set", "escape-wall-follower"]);
    assert_escaped(&r, "escape-2019, wall follower only");
}

#[test]
fn pico_escapes_3_by_3_m_rooms_with_the_doorway_near_a_corner() {
    // Seed 15: a 0.66 m doorway 0.37 m from a corner (PICO used to stick on
    // its jamb for ever); seed 19: a 0.85 m doorway whose approach fails,
    // so the wall follower must take it (it used to circle the room).
    for seed in [15, 19] {
        let s = seed.to_string();
        let r = run("escape-small.toml", &["--seed", &s]);
        assert_escaped(&r, &format!("escape-small seed {seed}"));
    }
}

#[test]
fn in_rooms_with_the_narrowest_doorways_the_rules_allow_pico_never_stands_still_30_s() {
    // The property over generated rooms: doorways from the narrowest the
    // rules allow (0.5 m, 9 cm wider than PICO) to 0.56 m, rooms of every
    // size; whatever happens, PICO is never still for 30 s, never bumps, and
    // gets out.
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("escape-narrowest.toml");
    std::fs::write(
        &scenario,
        "name = \"escape-narrowest\"\nchallenge = \"escape\"\ntime_limit_s = 300\nseed = 1\n\n\
         [generate]\nwidth = [3.0, 6.0]\ndepth = [3.0, 6.0]\ncorridor_width = [0.5, 0.56]\n\
         corridor_length = [3.8, 5.0]\n",
    )
    .unwrap();
    let out = dir.path().join("runs.jsonl");
    let runs = 40;
    let (code, stdout, stderr) = pico(&[
        "campaign",
        scenario.to_str().unwrap(),
        "--runs",
        &runs.to_string(),
        "--jobs",
        "2",
        "--seed",
        "1001",
        "--out",
        out.to_str().unwrap(),
    ]);
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(&out)
        .unwrap_or_else(|_| panic!("no results: {stdout}{stderr}"))
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), runs, "{stdout}{stderr}");
    for l in &lines {
        let what = format!("escape-narrowest seed {}: {l}", l["seed"]);
        assert!(l["max_standstill_s"].as_f64().unwrap() < 30.0, "{what}");
        assert_eq!(l["bumps"], 0, "{what}");
        assert_eq!(l["outcome"], "success", "{what}");
    }
    assert_eq!(code, Some(0), "{stdout}{stderr}");
}
