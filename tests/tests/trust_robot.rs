//! The second probe's findings (issue 35): files never written through a
//! link, recordings that are FIFOs refused at once, a closed stdout that
//! ends `pico` quietly. Real `pico`, real files.
#![allow(clippy::unwrap_used, clippy::expect_used)] // failed expectations are failed tests

use pico_tests::{bin, pico, workspace};
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

#[test]
fn a_closed_stdout_ends_pico_run_quietly_and_the_run_is_unharmed() {
    let dir = tempfile::tempdir().unwrap();
    let report = dir.path().join("report.json");
    let mut child = Command::new(bin("pico"))
        .arg("--config-dir")
        .arg(workspace().join("config"))
        .arg("run")
        .arg(workspace().join("config/scenarios/escape-random.toml"))
        .args(["--seed", "3", "--report"])
        .arg(&report)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // As `| head -1`: one line read, then the pipe closed.
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(first.starts_with("pico run: escape-random"), "{first}");
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let rep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(
        rep["outcome"], "success",
        "the run went on to its end: {rep}"
    );
}

#[test]
fn pico_pointmap_never_writes_through_a_link_even_a_dangling_one() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("elsewhere/planted.json");
    let link = dir.path().join("out.json");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    let map = workspace().join("maps/hospital-2019.json");
    let (code, _, err) = pico(&[
        "pointmap",
        map.to_str().unwrap(),
        "--out",
        link.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("never writes over one or through one"),
        "{err}"
    );
    assert!(!target.exists() && !dir.path().join("elsewhere").exists());
}

#[test]
fn tap_info_export_and_replay_refuse_a_fifo_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("run.picorec");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let f = fifo.to_str().unwrap();
    let mcap = dir.path().join("x.mcap");
    for args in [
        vec!["tap", "info", f],
        vec!["tap", "export", f, "--mcap", mcap.to_str().unwrap()],
        vec!["tap", "replay", f],
    ] {
        // A hang would be caught by nextest's timeout; it answers at once.
        let (code, _, err) = pico(&args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(err.contains("not a regular file"), "{args:?}: {err}");
    }
    assert!(!mcap.exists());
}
