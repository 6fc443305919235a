//! Point maps built from the map: `pico pointmap`, `pico run --pointmap`,
//! and a hospital scenario that names none.
#![allow(clippy::unwrap_used, clippy::expect_used)] // failed expectations are failed tests

use pico_tests::{pico, run_scenario, scratch, workspace};
use pico_world::report::Outcome;

/// The consecutive point pairs of every route the mission announced.
fn route_legs(run: &pico_tests::RunOutput) -> Vec<(usize, usize)> {
    let mut legs = Vec::new();
    for h in &run.report.mission_log {
        let Some((_, route)) = h
            .text
            .strip_prefix("route to cabinet ")
            .and_then(|t| t.split_once(": "))
        else {
            continue;
        };
        let ids: Vec<usize> = route
            .split(' ')
            .next()
            .unwrap_or("")
            .split('-')
            .filter_map(|id| id.parse().ok())
            .collect();
        legs.extend(ids.windows(2).map(|w| (w[0].min(w[1]), w[0].max(w[1]))));
    }
    legs
}

/// The paths of a point-map file, each as (smaller id, larger id).
fn paths(file: &std::path::Path) -> std::collections::BTreeSet<(usize, usize)> {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(file).unwrap()).unwrap();
    v["paths"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let (a, b) = (
                p[0].as_u64().unwrap() as usize,
                p[1].as_u64().unwrap() as usize,
            );
            (a.min(b), a.max(b))
        })
        .collect()
}

#[test]
fn a_built_point_map_drives_the_2019_final_and_is_never_written_over() {
    let dir = scratch();
    let out = dir.join("hospital-2019.points.json");
    let map = workspace().join("maps/hospital-2019.json");
    let (code, stdout, err) = pico(&[
        "pointmap",
        map.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{stdout}{err}");
    let built: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let n = built["points"].as_array().unwrap().len();
    assert!(n > 20, "more points than the seed's 20: {n}");
    let (code, _, err) = pico(&[
        "pointmap",
        map.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("never overwrites"), "{err}");

    let run = run_scenario(
        "hospital-2019-final.toml",
        &["--seed", "1", "--pointmap", out.to_str().unwrap()],
    );
    assert_eq!(run.report.outcome, Outcome::Success, "{}", run.stdout);
    assert_eq!(run.report.bumps, 0);
    // It planned on the built map: every leg is one of its paths, and some
    // are none of the seed's.
    let (built, seed) = (
        paths(&out),
        paths(&workspace().join("maps/hospital-2019.points.json")),
    );
    let legs = route_legs(&run);
    assert!(
        !legs.is_empty() && legs.iter().all(|l| built.contains(l)),
        "{legs:?}"
    );
    assert!(legs.iter().any(|l| !seed.contains(l)), "{legs:?}");
}

#[test]
fn a_hospital_scenario_without_a_point_map_plans_on_one_built_from_its_map() {
    let dir = scratch();
    let scenario = dir.join("no-points.toml");
    let map = workspace().join("maps/hospital-2019.json");
    std::fs::write(
        &scenario,
        format!(
            "name = \"no-points\"\nchallenge = \"hospital\"\nmap = {:?}\ncabinets = [3, 0]\n",
            map.display().to_string()
        ),
    )
    .unwrap();
    let run = run_scenario(scenario.to_str().unwrap(), &["--seed", "2"]);
    assert_eq!(run.report.outcome, Outcome::Success, "{}", run.stdout);
    assert!(
        run.dir.join("report.pointmap.json").exists(),
        "written beside the report"
    );
}

#[test]
fn a_map_with_a_cabinet_out_of_reach_gets_no_point_map_and_a_clear_error() {
    let dir = scratch();
    let map = dir.join("walled-in.json");
    // A room with the start area and a cabinet behind a wall with no door.
    std::fs::write(
        &map,
        r#"{"points": [
            {"x": 0, "y": 0}, {"x": 6, "y": 0}, {"x": 6, "y": 3}, {"x": 0, "y": 3},
            {"x": 3, "y": 0}, {"x": 3, "y": 3},
            {"x": 5, "y": 2.6}, {"x": 5.4, "y": 2.6}, {"x": 5.4, "y": 3}, {"x": 5, "y": 3},
            {"x": 1, "y": 1}, {"x": 2, "y": 1}, {"x": 2, "y": 2}, {"x": 1, "y": 2}],
          "walls": [[0, 1], [1, 2], [2, 3], [3, 0], [4, 5]],
          "cabinets": [[[7, 6], [6, 9], [9, 8], [8, 7]]],
          "start_area": [[10, 11], [11, 12], [12, 13], [13, 10]]}"#,
    )
    .unwrap();
    let (code, out, err) = pico(&["pointmap", map.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{out}{err}");
    assert!(
        err.starts_with("error: ")
            && err.contains("walled-in.json")
            && err.contains("cabinet 0 cannot be reached"),
        "{err}"
    );
}
