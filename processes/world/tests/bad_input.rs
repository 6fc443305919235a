//! One test per class of bad input: each is refused with the file and the
//! field named, never a panic (issue 3).
#![allow(clippy::unwrap_used)] // a failed unwrap here is a failed test

use pico_world::{Map, Scenario, WorldError};
use std::path::{Path, PathBuf};

fn maps() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../maps")
}

fn map_err(json: &str) -> String {
    Map::parse(Path::new("bad-map.json"), json)
        .unwrap_err()
        .to_string()
}

const SQUARE: &str = r#""points": [{"x": 0, "y": 0}, {"x": 4, "y": 0}, {"x": 4, "y": 4}, {"x": 0, "y": 4}],
    "walls": [[0, 1], [1, 2], [2, 3], [3, 0]]"#;

#[test]
fn the_project_maps_load() {
    let m = Map::load(&maps().join("hospital-2019.json")).unwrap();
    assert_eq!(m.cabinets.len(), 4);
    assert_eq!(m.doors.len(), 5);
    assert!(m.in_start_area(pico_world::Vec2::new(5.0, 2.5)));
    for f in ["escape-2019.json", "escape-narrow.json"] {
        Map::load(&maps().join(f)).unwrap();
    }
}

#[test]
fn a_missing_field_is_named() {
    let msg = map_err(r#"{"points": [{"x": 0, "y": 0}]}"#);
    assert!(msg.starts_with("bad-map.json"), "{msg}");
    assert!(msg.contains("missing field `walls`"), "{msg}");
    let msg = map_err(r#"{"points": [{"x": 0}], "walls": []}"#);
    assert!(msg.contains("missing field `y`"), "{msg}");
}

#[test]
fn an_index_out_of_range_is_named() {
    let msg =
        map_err(r#"{"points": [{"x": 0, "y": 0}, {"x": 1, "y": 0}], "walls": [[0, 1], [1, 7]]}"#);
    assert!(
        msg.contains("`walls[1]`") && msg.contains("point index 7 is out of range"),
        "{msg}"
    );
}

#[test]
fn a_non_finite_number_is_refused() {
    // JSON has no NaN; a number too large for f64 is what a file can hold.
    let msg = map_err(r#"{"points": [{"x": 1e999, "y": 0}], "walls": []}"#);
    assert!(msg.starts_with("bad-map.json"), "{msg}");
    // TOML does have nan and inf.
    let toml = format!(
        "name = \"x\"\nchallenge = \"escape\"\nmap = \"{}\"\n[start]\nx = nan\ny = 1.0\n[finish]\nsegment = [[0.0, 0.0], [1.0, 0.0]]\n",
        maps().join("escape-2019.json").display()
    );
    let msg = Scenario::parse(Path::new("s.toml"), &toml, None)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("`start.x`") && msg.contains("finite"), "{msg}");
}

#[test]
fn an_unknown_key_is_named() {
    let msg = map_err(&format!("{{{SQUARE}, \"wals\": []}}"));
    assert!(msg.contains("unknown field `wals`"), "{msg}");
    let toml = "name = \"x\"\nchallenge = \"escape\"\ntime_limt_s = 3\n";
    let msg = Scenario::parse(Path::new("s.toml"), toml, None)
        .unwrap_err()
        .to_string();
    assert!(
        msg.starts_with("s.toml") && msg.contains("unknown field `time_limt_s`"),
        "{msg}"
    );
    let toml = format!(
        "name = \"x\"\nchallenge = \"escape\"\nmap = \"{}\"\n[finish]\nsegment = [[8.5, 1.5], [8.5, 2.5]]\n[noise]\nrange_nois_m = 0.1\n",
        maps().join("escape-2019.json").display()
    );
    let msg = Scenario::parse(Path::new("s.toml"), &toml, None)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("`noise.range_nois_m`") && msg.contains("range_noise_m"),
        "{msg}"
    );
}

#[test]
fn a_cabinet_that_is_not_four_segments_is_refused() {
    let msg = map_err(&format!(
        "{{{SQUARE}, \"cabinets\": [[[0, 1], [1, 2], [2, 3]]]}}"
    ));
    assert!(
        msg.contains("`cabinets[0]`") && msg.contains("expected four segments"),
        "{msg}"
    );
    let msg = map_err(&format!(
        "{{{SQUARE}, \"cabinets\": [[[0, 1], [2, 3], [1, 2], [3, 0]]]}}"
    ));
    assert!(msg.contains("closed loop"), "{msg}");
}

#[test]
fn a_start_area_outside_the_walls_is_refused() {
    let toml = format!(
        "name = \"x\"\nchallenge = \"escape\"\nmap = \"{}\"\n[start]\narea = [[20.0, 20.0], [21.0, 20.0], [21.0, 21.0]]\n[finish]\nsegment = [[8.5, 1.5], [8.5, 2.5]]\n",
        maps().join("escape-2019.json").display()
    );
    let msg = Scenario::parse(Path::new("s.toml"), &toml, None)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("`start.area`") && msg.contains("outside the walls"),
        "{msg}"
    );
}

#[test]
fn an_unreadable_file_is_named() {
    let err = Scenario::load(Path::new("/nonexistent/scenario.toml"), None).unwrap_err();
    assert!(matches!(err, WorldError::Read { .. }));
    assert!(err.to_string().contains("/nonexistent/scenario.toml"));
    // A scenario naming a map that does not exist names the map file.
    let toml = "name = \"x\"\nchallenge = \"escape\"\nmap = \"no-such-map.json\"\n";
    let msg = Scenario::parse(Path::new("/tmp/s.toml"), toml, None)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("no-such-map.json"), "{msg}");
}

#[test]
fn unknown_cabinets_and_doors_are_refused() {
    let base = format!(
        "name = \"x\"\nchallenge = \"hospital\"\nmap = \"{}\"\n",
        maps().join("hospital-2019.json").display()
    );
    let msg = Scenario::parse(
        Path::new("s.toml"),
        &format!("{base}cabinets = [0, 9]\n"),
        None,
    )
    .unwrap_err()
    .to_string();
    assert!(
        msg.contains("`cabinets[1]`") && msg.contains("cabinet 9 does not exist"),
        "{msg}"
    );
    let msg = Scenario::parse(
        Path::new("s.toml"),
        &format!("{base}cabinets = [0]\n[[doors]]\nindex = 5\nclosed = true\n"),
        None,
    )
    .unwrap_err()
    .to_string();
    assert!(msg.contains("`doors[0].index`"), "{msg}");
}

#[test]
fn every_project_scenario_loads() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/scenarios");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            Scenario::load(&path, None).unwrap_or_else(|e| panic!("{e}"));
            n += 1;
        }
    }
    assert!(n >= 4);
}
