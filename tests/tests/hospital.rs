//! The hospital end to end: the whole process set (sim, perception,
//! detection, the corners localiser, planner, mission, drive) under the
//! supervisor in lockstep (issue 7).
#![allow(clippy::unwrap_used, clippy::expect_used)] // failed expectations are failed tests

use pico_tests::{RunOutput, run_scenario};
use pico_world::report::Outcome;

fn assert_success(run: &RunOutput, what: &str) {
    let r = &run.report;
    let say = || format!("{what}: {r:#?}\n{}", run.stdout);
    assert_eq!(r.outcome, Outcome::Success, "{}", say());
    assert_eq!(r.bumps, 0, "{}", say());
    assert!(r.max_standstill_s < 30.0, "{}", say());
    assert_eq!(r.late_ticks, 0, "{}", say());
    assert!(r.localisation_rms_m.unwrap() < 0.05, "{}", say());
}

fn open(seed: u32) {
    let s = seed.to_string();
    let run = run_scenario(
        "hospital-2019-open.toml",
        &["--seed", &s, "--cabinets", "0", "1", "2", "3"],
    );
    assert_success(&run, &format!("hospital-2019-open seed {seed}"));
    assert_eq!(run.report.cabinets_visited, vec![0, 1, 2, 3]);
    // Every arrival was announced, and a snapshot saved.
    for c in 0..4 {
        assert!(
            run.stdout
                .contains(&format!("PICO says: I arrived at cabinet {c}"))
        );
        let snap = std::fs::read_to_string(run.dir.join(format!("cabinet-{c}.svg"))).unwrap();
        assert!(
            snap.starts_with("<svg") && snap.contains("circle"),
            "snapshot {c}"
        );
    }
}

fn final_2019(seed: u32) {
    let s = seed.to_string();
    let run = run_scenario(
        "hospital-2019-final.toml",
        &["--seed", &s, "--cabinets", "0", "1", "3"],
    );
    assert_success(&run, &format!("hospital-2019-final seed {seed}"));
    assert_eq!(run.report.cabinets_visited, vec![0, 1, 3]);
    // The closed door on path 14-15 is found, reported and driven around
    // through the hallway.
    let out = &run.stdout;
    assert!(out.contains("path 14-15 is blocked"), "{out}");
    let detour = out
        .lines()
        .find(|l| l.contains("route to cabinet 1") && l.contains("-8-"))
        .unwrap_or_else(|| panic!("no route to cabinet 1 through the hallway: {out}"));
    assert!(!detour.contains("14-15"), "{detour}");
    // The report has it too: the path reported blocked, then the way round.
    let log = &run.report.mission_log;
    let text = |e: &pico_world::report::Heard| e.text.clone();
    let blocked = log
        .iter()
        .position(|e| text(e) == "path 14-15 is blocked")
        .unwrap_or_else(|| panic!("no blocked path in the report: {log:?}"));
    assert!(
        log[blocked..]
            .iter()
            .any(|e| text(e).starts_with("route to cabinet 1:") && text(e).contains("-8-")),
        "no detour in the report"
    );
}

#[test]
fn open_seed_1() {
    open(1);
}
#[test]
fn open_seed_2() {
    open(2);
}
#[test]
fn open_seed_3() {
    open(3);
}
#[test]
fn open_seed_4() {
    open(4);
}
#[test]
fn open_seed_5() {
    open(5);
}
#[test]
fn final_seed_1() {
    final_2019(1);
}
#[test]
fn final_seed_2() {
    final_2019(2);
}
#[test]
fn final_seed_3() {
    final_2019(3);
}
#[test]
fn final_seed_4() {
    final_2019(4);
}
#[test]
fn final_seed_5() {
    final_2019(5);
}

#[test]
fn a_box_on_the_hallway_path_is_driven_round_while_a_person_walks_past() {
    // The layout PICO used to fail in: a 0.5 m box on the hallway's path
    // with 0.65 m free beside it, the door 14-15 closed (the hallway is the
    // only way to cabinet 1) and a person walking the hallway.
    for seed in [1, 2] {
        let s = seed.to_string();
        let run = run_scenario("hospital-hallway-box.toml", &["--seed", &s]);
        let what = format!("hospital-hallway-box seed {seed}");
        assert_success(&run, &what);
        let said = |text: &str| run.report.mission_log.iter().any(|h| h.text.contains(text));
        assert!(
            said("going round what blocks the way to point 18"),
            "{what}: {}",
            run.stdout
        );
        // The hallway was never reported blocked; the closed door was.
        assert!(
            !said("path 19-18 is blocked") && !said("path 18-19 is blocked"),
            "{what}: {}",
            run.stdout
        );
        assert!(said("path 14-15 is blocked"), "{what}: {}", run.stdout);
        assert!(
            said("the door on path 14-15 is closed"),
            "{what}: {}",
            run.stdout
        );
    }
}

#[test]
fn an_unknown_cabinet_is_refused_before_anything_starts() {
    let (code, out, err) = pico_tests::pico(&[
        "run",
        pico_tests::workspace()
            .join("config/scenarios/hospital-2019-open.toml")
            .to_str()
            .unwrap(),
        "--cabinets",
        "0",
        "7",
    ]);
    assert_eq!(code, Some(2), "{out}{err}");
    assert!(err.contains("cabinet 7 does not exist"), "{err}");
}

/// Asserts two runs' reports are the same key by key, less the wall-clock
/// figures.
fn assert_same_run(a: pico_world::report::Report, b: pico_world::report::Report, what: &str) {
    let strip =
        |r: pico_world::report::Report| serde_json::to_value(r.without_wall_clock()).unwrap();
    let (a, b) = (strip(a), strip(b));
    let keys: Vec<&String> = a
        .as_object()
        .unwrap()
        .keys()
        .filter(|k| a[k.as_str()] != b[k.as_str()])
        .collect();
    assert!(
        keys.is_empty(),
        "{what}; these differ: {keys:?}\n{}",
        keys.iter()
            .map(|k| format!("{k}: {} vs {}", a[k.as_str()], b[k.as_str()]))
            .collect::<Vec<_>>()
            .join("\n")
    );
}

#[test]
fn a_lockstep_hospital_run_is_repeatable() {
    let a = run_scenario("hospital-2019-final.toml", &["--seed", "7"]).report;
    let b = run_scenario(
        "hospital-2019-final.toml",
        &["--seed", "7", "--cabinets", "0", "1", "3"],
    )
    .report;
    assert_same_run(a, b, "the same seed gives the same run");
}

#[test]
fn a_ring_that_spins_runs_the_same_as_one_that_blocks() {
    // `--spin-us` changes how the stages wait, never what they see: the
    // gating is the stages' own, on ticks.
    let blocking = run_scenario(
        "hospital-2019-final.toml",
        &["--seed", "4", "--spin-us", "0"],
    )
    .report;
    let spinning = run_scenario(
        "hospital-2019-final.toml",
        &["--seed", "4", "--spin-us", "2000"],
    )
    .report;
    assert_same_run(blocking, spinning, "spinning changed the run");
}

#[test]
fn a_box_that_wakes_moves_only_once_pico_comes_within_its_radius() {
    let dir = pico_tests::scratch();
    let trace = dir.join("trace.jsonl");
    let run = run_scenario(
        "hospital-mover.toml",
        &["--seed", "1", "--trace", trace.to_str().unwrap()],
    );
    assert_success(&run, "hospital-mover seed 1");
    // The scenario's box: at (4.4, 6.15) until PICO's centre is within
    // 1.5 m of it, then down its path to (4.4, 4.95).
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(&trace)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let at = |t: &serde_json::Value, k: usize| t["movers"][0][k].as_f64().unwrap();
    let pico = |t: &serde_json::Value| (t["x_m"].as_f64().unwrap(), t["y_m"].as_f64().unwrap());
    let near = lines
        .iter()
        .position(|t| {
            let (x, y) = pico(t);
            (x - 4.4).hypot(y - 6.15) <= 1.5
        })
        .expect("PICO came near the box");
    assert!(near > 0);
    for t in &lines[..near] {
        assert_eq!(
            (at(t, 0), at(t, 1)),
            (4.4, 6.15),
            "still before PICO came near"
        );
    }
    assert!(
        at(&lines[near + 2], 1) < 6.15,
        "it moved once PICO came near"
    );
    let last = lines.last().unwrap();
    assert!(
        (at(last, 1) - 4.95).abs() < 1e-6,
        "it stays at its path's end"
    );
}

/// A scenario on the 2019 map going to cabinet 1 with the door 14-15
/// closed (so through the hallway), with `extra` obstacles and people, in a
/// temporary folder; the run's report and its ground-truth trace.
fn hallway_run(name: &str, extra: &str, seed: u32) -> (RunOutput, Vec<serde_json::Value>) {
    let dir = tempfile::tempdir().unwrap();
    let maps = pico_tests::workspace().join("maps");
    let scenario = dir.path().join(format!("{name}.toml"));
    std::fs::write(
        &scenario,
        format!(
            "name = {name:?}\nchallenge = \"hospital\"\nmap = {:?}\npointmap = {:?}\n\
             cabinets = [1]\ntime_limit_s = 300\nseed = 1\n\n[start]\nyaw = \"random\"\n\n\
             [[doors]]\nindex = 0\nclosed = true\n\n{extra}",
            maps.join("hospital-2019.json").display().to_string(),
            maps.join("hospital-2019.points.json").display().to_string(),
        ),
    )
    .unwrap();
    let trace = dir.path().join("trace.jsonl");
    let s = seed.to_string();
    let run = run_scenario(
        scenario.to_str().unwrap(),
        &["--seed", &s, "--trace", trace.to_str().unwrap()],
    );
    let trace = std::fs::read_to_string(&trace)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    (run, trace)
}

/// Asserts that the run reported no path blocked but the one through the
/// closed door (14-15).
fn only_the_door_blocked(run: &RunOutput, what: &str) {
    let blocked: Vec<&str> = run
        .stdout
        .lines()
        .filter(|l| l.contains(" is blocked") && l.contains("path "))
        .collect();
    assert!(
        blocked.iter().all(|l| l.contains("path 14-15")),
        "{what}: {blocked:?}"
    );
}

/// (PICO's x, y, its speed over the tick before, the person's x, y and
/// their y-velocity) at every tick of a trace.
fn moments(trace: &[serde_json::Value]) -> Vec<[f64; 6]> {
    let f = |v: &serde_json::Value| v.as_f64().unwrap();
    trace
        .windows(2)
        .map(|w| {
            let (a, b) = (&w[0], &w[1]);
            let dt = f(&b["t_s"]) - f(&a["t_s"]);
            let (x, y) = (f(&b["x_m"]), f(&b["y_m"]));
            let v = (x - f(&a["x_m"])).hypot(y - f(&a["y_m"])) / dt;
            let (p, q) = (&a["people"][0], &b["people"][0]);
            [x, y, v, f(&q[0]), f(&q[1]), (f(&q[1]) - f(&p[1])) / dt]
        })
        .collect()
}

#[test]
fn pico_follows_a_person_along_a_passage_without_reporting_the_way_blocked() {
    // Two boxes leave a 0.7 m wide, 1 m long passage on the hallway's path
    // (19-18); a person walks up and down it. PICO, going south through the
    // hallway, comes up behind the person walking south in the passage.
    let extra = "[[obstacles]]\npolygon = [[2.7, 2.6], [3.15, 2.6], [3.15, 3.6], [2.7, 3.6]]\n\n\
                 [[obstacles]]\npolygon = [[3.85, 2.6], [4.3, 2.6], [4.3, 3.6], [3.85, 3.6]]\n\n\
                 [[people]]\nradius = 0.2\nspeed = 0.3\npath = [[3.5, 5.2], [3.5, 0.6]]\n";
    for seed in [1, 4] {
        let (run, trace) = hallway_run("follow-in-a-passage", extra, seed);
        let what = format!("follow-in-a-passage seed {seed}");
        assert_success(&run, &what);
        // Behind the person, both going south in the passage, within 1.4 m.
        let following = moments(&trace)
            .iter()
            .filter(|&&[x, y, v, px, py, pvy]| {
                (3.1..3.9).contains(&x)
                    && (2.2..4.2).contains(&y)
                    && (0.0..1.4).contains(&(y - py))
                    && (x - px).abs() < 0.4
                    && v > 0.05
                    && pvy < 0.0
            })
            .count();
        assert!(
            following >= 30,
            "{what}: PICO followed for {following} ticks\n{}",
            run.stdout
        );
        // Only the closed door was reported blocked.
        only_the_door_blocked(&run, &what);
    }
}

#[test]
fn pico_yields_to_a_person_coming_towards_it_in_a_passage_then_passes() {
    // A box fills the hallway's path (19-18) but for one 0.65 m passage on
    // its east; a person walks up and down through it. PICO, going south,
    // meets the person coming north in the passage: it keeps out of the
    // passage (and out of their way) until they have come out of it and
    // gone by, then goes through.
    let extra = "[[obstacles]]\npolygon = [[2.7, 2.6], [3.65, 2.6], [3.65, 3.6], [2.7, 3.6]]\n\n\
                 [[people]]\nradius = 0.2\nspeed = 0.3\npath = [[4.0, 0.6], [4.0, 5.2]]\n";
    let in_passage = |y: f64| (2.6..=3.6).contains(&y);
    for seed in [11, 16] {
        let (run, trace) = hallway_run("yield-in-a-passage", extra, seed);
        let what = format!("yield-in-a-passage seed {seed}");
        assert_success(&run, &what);
        let m = moments(&trace);
        // They meet: the person in the passage coming north, PICO north of
        // it, within 1.2 m of them.
        let met = m
            .iter()
            .position(|&[x, y, _, px, py, pvy]| {
                in_passage(py) && pvy > 0.1 && y > 3.6 && (x - px).hypot(y - py) < 1.2
            })
            .unwrap_or_else(|| panic!("{what}: PICO never met the person in the passage"));
        // Until they are out of it, PICO stays out of it.
        let out = met
            + m[met..]
                .iter()
                .position(|&[.., py, _]| py > 3.9)
                .unwrap_or_else(|| panic!("{what}: the person never came out of the passage"));
        assert!(
            m[met..out].iter().all(|&[_, y, ..]| y >= 3.6),
            "{what}: PICO went into the passage while the person came through it"
        );
        // Then PICO goes through it.
        assert!(
            m[out..]
                .iter()
                .any(|&[x, y, ..]| y < 2.6 && (3.65..4.3).contains(&x)),
            "{what}: PICO did not go through the passage"
        );
        // The way was never reported blocked for the person.
        only_the_door_blocked(&run, &what);
    }
}
