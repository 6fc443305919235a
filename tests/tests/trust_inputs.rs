//! Bad input never reaches a worker (issue 19, items 6–8, 10 and 11): every
//! file a set reads is checked by `pico run` before anything starts, numbers
//! that parse but cannot be meant are refused by key, reads are bounded, and
//! a refused run leaves nothing behind. Real `pico` and real workers.
#![allow(clippy::unwrap_used, clippy::expect_used)] // failed expectations are failed tests

use pico_tests::{bin, pico, workspace};
use std::path::{Path, PathBuf};

/// A scenario file in `dir` made from the 2019 open hospital with the map
/// and point map given (absolute paths) and `extra` lines appended.
fn hospital(dir: &Path, name: &str, pointmap: &Path, extra: &str) -> PathBuf {
    let maps = workspace().join("maps");
    let text = format!(
        "name = \"{name}\"\nchallenge = \"hospital\"\nmap = \"{}\"\npointmap = \"{}\"\ncabinets = [0]\nseed = 1\n{extra}",
        maps.join("hospital-2019.json").display(),
        pointmap.display()
    );
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

/// `pico run SCENARIO --cabinets 0` run from `cwd`; (status, stderr).
fn run_in(cwd: &Path, scenario: &Path, extra: &[&str]) -> (Option<i32>, String) {
    let out = std::process::Command::new(bin("pico"))
        .arg("--config-dir")
        .arg(workspace().join("config"))
        .arg("run")
        .arg(scenario)
        .args(extra)
        .current_dir(cwd)
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The 2019 point map as JSON, changed by `change`.
fn pointmap(dir: &Path, name: &str, change: impl Fn(&mut serde_json::Value)) -> PathBuf {
    let text = std::fs::read_to_string(workspace().join("maps/hospital-2019.points.json")).unwrap();
    let mut pm: serde_json::Value = serde_json::from_str(&text).unwrap();
    change(&mut pm);
    let path = dir.join(format!("{name}.json"));
    std::fs::write(&path, pm.to_string()).unwrap();
    path
}

/// The first point of a point map placed by x and y (not by its cabinet).
fn placed(pm: &mut serde_json::Value) -> &mut serde_json::Value {
    pm["points"]
        .as_array_mut()
        .unwrap()
        .iter_mut()
        .find(|p| p.get("x").is_some())
        .unwrap()
}

#[test]
fn a_bad_point_map_is_refused_before_anything_starts_and_nothing_is_left() {
    let dir = tempfile::tempdir().unwrap();
    type Change = fn(&mut serde_json::Value);
    let cases: [(&str, Change, &str); 10] = [
        (
            "self-path",
            |pm| {
                pm["paths"]
                    .as_array_mut()
                    .unwrap()
                    .push(serde_json::json!([3, 3, 1.0]))
            },
            "to itself",
        ),
        (
            "duplicate-id",
            |pm| pm["points"][1]["id"] = 0.into(),
            "appears twice",
        ),
        (
            "cabinet-on-no-point",
            |pm| pm["points"][0]["cabinet"] = serde_json::Value::Null,
            "points[0]",
        ),
        (
            "negative-weight",
            |pm| pm["paths"][0][2] = (-1.0).into(),
            "positive",
        ),
        (
            "unknown-point",
            |pm| pm["paths"][0][1] = 99.into(),
            "out of range",
        ),
        (
            "duplicate-path",
            |pm| {
                let first = pm["paths"][0].clone();
                pm["paths"].as_array_mut().unwrap().push(first);
            },
            "given twice",
        ),
        (
            "no-paths",
            |pm| pm["paths"] = serde_json::json!([]),
            "no paths",
        ),
        (
            "huge-id",
            |pm| pm["points"][2]["id"] = serde_json::json!(1u64 << 60),
            "out of range",
        ),
        (
            "far-outside",
            |pm| placed(pm)["x"] = 500.0.into(),
            "outside the map's walls",
        ),
        (
            "unknown-cabinet",
            |pm| placed(pm)["cabinet"] = 9.into(),
            "cabinet 9 is not on the map",
        ),
    ];
    for (name, change, want) in cases {
        let pm = pointmap(dir.path(), name, change);
        let scenario = hospital(dir.path(), name, &pm, "");
        let cwd = tempfile::tempdir().unwrap();
        let instance = format!("pm{}", std::process::id());
        let (code, err) = run_in(
            cwd.path(),
            &scenario,
            &["--cabinets", "0", "--instance", &instance],
        );
        assert_eq!(code, Some(2), "{name}: {err}");
        assert!(
            err.contains(&pm.display().to_string()),
            "{name}: the file is named: {err}"
        );
        assert!(err.contains(want), "{name}: expected `{want}` in: {err}");
        assert!(err.starts_with("error: "), "{name}: one plain error: {err}");
        // Nothing ran: no output folder, no shared memory, no restarts.
        assert!(
            !cwd.path().join("out").exists(),
            "{name}: an output folder was made"
        );
        let inst = pico_harness::Instance::new(&instance).unwrap();
        assert!(
            inst.shm_entries().is_empty(),
            "{name}: {:?}",
            inst.shm_entries()
        );
        assert!(
            !inst.root_dir().exists(),
            "{name}: an instance directory was left: {}",
            inst.root_dir().display()
        );
        assert!(!err.contains("restarting"), "{name}: {err}");
    }
}

#[test]
fn numbers_that_parse_but_cannot_be_meant_are_refused_by_key() {
    let dir = tempfile::tempdir().unwrap();
    let pm = workspace().join("maps/hospital-2019.points.json");
    let cases = [
        (
            "jitter",
            "[[obstacles]]\npolygon = [[1.5, 1.0], [1.8, 1.0], [1.8, 1.3]]\njitter = 1e308\n",
            "obstacles[0].jitter",
        ),
        (
            "noise",
            "[noise]\nrange_noise_m = 1e308\n",
            "noise.range_noise_m",
        ),
        ("dust", "[noise]\ndust_rate = 1e308\n", "noise.dust_rate"),
        ("limit-huge", "time_limit_s = 1e308\n", "time_limit_s"),
        ("limit-tiny", "time_limit_s = 1e-300\n", "time_limit_s"),
        (
            "person-speed",
            "[[people]]\nradius = 0.2\nspeed = 1e308\npath = [[4.0, 0.5], [4.0, 5.3]]\n",
            "people[0].speed",
        ),
        (
            "person-one-point",
            "[[people]]\nradius = 0.2\nspeed = 0.5\npath = [[4.0, 0.5]]\n",
            "people[0].path",
        ),
        (
            "crossing-obstacle",
            "[[obstacles]]\npolygon = [[1.5, 1.0], [1.8, 1.3], [1.8, 1.0], [1.5, 1.3]]\n",
            "obstacles[0].polygon",
        ),
    ];
    for (name, extra, key) in cases {
        let scenario = hospital(dir.path(), name, &pm, extra);
        let (code, err) = run_in(dir.path(), &scenario, &["--check"]);
        assert_eq!(code, Some(2), "{name}: {err}");
        assert!(
            err.contains(&format!("`{key}`")),
            "{name}: expected `{key}` in: {err}"
        );
    }
    // A map coordinate of 1e308 and a zero-length finish line.
    let map_text = std::fs::read_to_string(workspace().join("maps/escape-2019.json")).unwrap();
    let mut map: serde_json::Value = serde_json::from_str(&map_text).unwrap();
    map["points"][0]["x"] = 1e308.into();
    let bad_map = dir.path().join("far.json");
    std::fs::write(&bad_map, map.to_string()).unwrap();
    let escape = |name: &str, map: &Path, finish: &str| {
        let path = dir.path().join(format!("{name}.toml"));
        std::fs::write(
            &path,
            format!("name = \"{name}\"\nchallenge = \"escape\"\nmap = \"{}\"\n[finish]\nsegment = {finish}\n", map.display()),
        )
        .unwrap();
        path
    };
    let (code, err) = run_in(
        dir.path(),
        &escape("far", &bad_map, "[[8.5, 1.5], [8.5, 2.5]]"),
        &["--check"],
    );
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("`points[0]`") && err.contains("-1000 to 1000"),
        "{err}"
    );
    let map = workspace().join("maps/escape-2019.json");
    let (code, err) = run_in(
        dir.path(),
        &escape("zero", &map, "[[8.5, 1.5], [8.5, 1.5]]"),
        &["--check"],
    );
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("`finish.segment`"), "{err}");
    // A worker's own configuration: drive's top speed below zero.
    let drive = dir.path().join("drive.toml");
    std::fs::write(&drive, "max-speed-mps = -1\n").unwrap();
    let out = std::process::Command::new(bin("pico-drive"))
        .args(["--check", "--config"])
        .arg(&drive)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("`max-speed-mps`") && err.contains("0.01 to 0.5"),
        "{err}"
    );
}

#[test]
fn command_line_numbers_and_names_are_checked_before_anything_runs() {
    let scenario = workspace().join("config/scenarios/hospital-2019-open.toml");
    let scenario = scenario.to_str().unwrap();
    let points = workspace().join("maps/hospital-2019.points.json");
    let long = "x".repeat(pico_harness::Instance::max_name_len() + 1);
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec![
                "plan",
                points.to_str().unwrap(),
                "0",
                "3",
                "--block",
                "4-999",
            ],
            "point 999 does not exist",
        ),
        (
            vec!["run", scenario, "--swap-at", "10=bogus"],
            "unknown variant `bogus`",
        ),
        (
            vec!["tap", "replay", "x.picorec", "--speed", "1e-300"],
            "0.01 to 1000",
        ),
        (vec!["campaign", scenario, "--runs", "0"], "--runs"),
        (vec!["campaign", scenario, "--jobs", "0"], "1 to 256"),
        (vec!["run", scenario, "--instance", &long], "characters"),
        (
            vec!["run", scenario, "--localiser", "bogus"],
            "--localiser bogus",
        ),
        (vec!["run", scenario, "--chaos", "bogus"], "unknown fault"),
    ];
    for (args, want) in cases {
        let cwd = tempfile::tempdir().unwrap();
        let out = std::process::Command::new(bin("pico"))
            .arg("--config-dir")
            .arg(workspace().join("config"))
            .args(&args)
            .current_dir(cwd.path())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: expected `{want}` in: {err}");
        assert!(
            !cwd.path().join("out").exists(),
            "{args:?} left an output folder"
        );
    }
}

#[test]
fn a_fifo_or_a_device_as_input_is_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("scenario.toml");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap();
    assert!(made.success());
    let (code, err) = run_in(dir.path(), &fifo, &["--check"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("not a regular file"), "{err}");
    let scenario = dir.path().join("zero.toml");
    std::fs::write(
        &scenario,
        "name = \"zero\"\nchallenge = \"escape\"\nmap = \"/dev/zero\"\n[finish]\nsegment = [[8.5, 1.5], [8.5, 2.5]]\n",
    )
    .unwrap();
    let (code, err) = run_in(dir.path(), &scenario, &["--check"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("/dev/zero") && err.contains("not a regular file"),
        "{err}"
    );
}

#[test]
fn control_characters_in_a_scenario_name_never_reach_the_terminal() {
    let dir = tempfile::tempdir().unwrap();
    let pm = workspace().join("maps/hospital-2019.points.json");
    let scenario = hospital(dir.path(), "rtl", &pm, "");
    let text = std::fs::read_to_string(&scenario)
        .unwrap()
        .replace("name = \"rtl\"", "name = \"evil\\u202Ecod.exe\\u0007\"");
    std::fs::write(&scenario, text).unwrap();
    let (code, err) = run_in(dir.path(), &scenario, &["--check"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("`name`"), "{err}");
    assert!(
        !err.contains('\u{202E}') && !err.contains('\u{7}'),
        "raw control characters: {err:?}"
    );
    assert!(err.contains("\\u{202e}"), "escaped: {err}");
}

#[test]
fn every_shipped_scenario_passes_the_check() {
    for entry in std::fs::read_dir(workspace().join("config/scenarios")).unwrap() {
        let path = entry.unwrap().path();
        let (code, out, err) = pico(&["run", path.to_str().unwrap(), "--check"]);
        assert_eq!(code, Some(0), "{}: {out}{err}", path.display());
    }
}
