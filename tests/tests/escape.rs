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
    let dir = std::env::temp_dir().join(format!("pico-escape-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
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
