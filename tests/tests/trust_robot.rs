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
        err.contains("never overwrites a file nor writes through a link"),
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

/// Where PICO truly is in the run of `instance`.
fn truth(instance: &str) -> (f64, f64) {
    let t = pico_tests::tap_sample(instance, "sim/truth");
    (t["x_m"].as_f64().unwrap(), t["y_m"].as_f64().unwrap())
}

/// The processes whose parent is `pid`, with their states (`/proc`).
fn children_states(pid: u32) -> Vec<(u32, char)> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(p) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(format!("/proc/{p}/stat")) else {
            continue;
        };
        // pid (comm) state ppid …: comm may hold spaces, so split after ')'.
        let rest = stat.rsplit_once(')').map_or("", |r| r.1);
        let mut f = rest.split_whitespace();
        let state = f.next().and_then(|s| s.chars().next()).unwrap_or('?');
        if f.next().and_then(|s| s.parse::<u32>().ok()) == Some(pid) {
            out.push((p, state));
        }
    }
    out
}

#[test]
#[allow(clippy::disallowed_methods)] // real time: the waits are wall time
fn a_stopped_supervisor_stops_pico_and_ctrl_z_stops_the_whole_set() {
    use std::time::Duration;
    let dir = tempfile::tempdir().unwrap();
    let instance = format!("sstop{}", std::process::id());
    let report = dir.path().join("report.json");
    let log = dir.path().join("run.log");
    let mut run = Command::new(bin("pico"))
        .arg("--config-dir")
        .arg(workspace().join("config"))
        .arg("run")
        .arg(workspace().join("config/scenarios/hospital-2019-open.toml"))
        .args(["--cabinets", "0", "--realtime", "--instance", &instance])
        .arg("--report")
        .arg(&report)
        .env("PICO_LOG", "warn")
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&log).unwrap())
        .spawn()
        .unwrap();
    let pid = run.id();
    let signal = |s: i32| {
        // SAFETY: kill with a pid and a valid signal.
        unsafe { libc::kill(pid as i32, s) };
    };
    // Under way: PICO has left its start.
    let start = loop {
        std::thread::sleep(Duration::from_millis(200));
        if children_states(pid).len() >= 7 {
            break truth(&instance);
        }
    };
    loop {
        let now = truth(&instance);
        if (now.0 - start.0).hypot(now.1 - start.1) > 0.3 {
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    // SIGSTOP the supervisor: within its timeout (1 s) drive stops PICO and
    // says why; the base decelerates it (1 m/s², 0.5 s from top speed).
    signal(libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(1800));
    let a = truth(&instance);
    std::thread::sleep(Duration::from_millis(700));
    let b = truth(&instance);
    assert!(
        (a.0 - b.0).hypot(a.1 - b.1) < 0.005,
        "PICO moved on unsupervised: {a:?} → {b:?}"
    );
    let said = std::fs::read_to_string(&log).unwrap();
    assert!(
        said.contains("the supervisor has been silent for 1.") && said.contains("PICO stopped"),
        "{said}"
    );
    signal(libc::SIGCONT);
    // Ctrl-Z (SIGTSTP): every worker stops with the supervisor; SIGCONT
    // (`fg`) resumes them all.
    std::thread::sleep(Duration::from_millis(1500));
    signal(libc::SIGTSTP);
    std::thread::sleep(Duration::from_millis(800));
    let states = children_states(pid);
    assert!(
        states.len() >= 7 && states.iter().all(|s| s.1 == 'T'),
        "{states:?}"
    );
    signal(libc::SIGCONT);
    std::thread::sleep(Duration::from_millis(500));
    assert!(children_states(pid).iter().all(|s| s.1 != 'T'));
    let status = run.wait().unwrap();
    let rep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(rep["outcome"], "success", "{status:?} {rep}");
    assert_eq!(rep["bumps"], 0);
    let said = std::fs::read_to_string(&log).unwrap();
    assert!(said.contains("the supervisor beats again"), "{said}");
    assert!(
        !said.contains("hangs"),
        "no worker was taken for hung: {said}"
    );
}

/// A square room of side `side` m with its corner at `at`, a cabinet at the
/// middle of its south wall and a start area of `start` m square at 1 m in.
fn room(side: f64, at: f64, start: f64) -> serde_json::Value {
    let (a, b) = (at, at + side);
    let (c0, c1) = (at + side / 2.0 - 0.2, at + side / 2.0 + 0.2);
    let (s0, s1) = (at + 1.0, at + 1.0 + start);
    let p = |x: f64, y: f64| serde_json::json!({"x": x, "y": y});
    serde_json::json!({
        "points": [p(a, a), p(b, a), p(b, b), p(a, b),
                   p(c0, a + 0.4), p(c0, a), p(c1, a), p(c1, a + 0.4),
                   p(s0, s0), p(s1, s0), p(s1, s1), p(s0, s1)],
        "walls": [[0, 1], [1, 2], [2, 3], [3, 0]],
        "cabinets": [[[4, 7], [7, 6], [6, 5], [5, 4]]],
        "doors": [],
        "start_area": [[8, 9], [9, 10], [10, 11], [11, 8]]
    })
}

#[test]
fn maps_too_large_for_the_documented_limits_are_refused_before_the_work() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, map: serde_json::Value| {
        let path = dir.path().join(name);
        std::fs::write(&path, map.to_string()).unwrap();
        path
    };
    // ±1000 m (each coordinate within the documented range): more than the
    // 100 m a map may span.
    let huge = write("huge.json", room(2000.0, -1000.0, 1.0));
    let (code, _, err) = pico(&["pointmap", huge.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("expected at most 100 m each way"), "{err}");
    // A 100 m room: within the span, but its point map would need more than
    // 2000 points; refused as such, not built and then refused.
    let big = write("big.json", room(99.0, 0.0, 1.0));
    let (code, _, err) = pico(&["pointmap", big.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("more than 2000 points"), "{err}");
    // A start area with no place for PICO: no one-point map.
    let nook = serde_json::json!({
        "points": [{"x": 0, "y": 0}, {"x": 4, "y": 0}, {"x": 4, "y": 4}, {"x": 0, "y": 4},
                   {"x": 1.8, "y": 0.4}, {"x": 1.8, "y": 0}, {"x": 2.2, "y": 0}, {"x": 2.2, "y": 0.4},
                   {"x": 0.0, "y": 3.9}, {"x": 0.1, "y": 3.9}, {"x": 0.1, "y": 4.0}, {"x": 0.0, "y": 4.0}],
        "walls": [[0, 1], [1, 2], [2, 3], [3, 0]],
        "cabinets": [[[4, 7], [7, 6], [6, 5], [5, 4]]],
        "doors": [],
        "start_area": [[8, 9], [9, 10], [10, 11], [11, 8]]
    });
    let nook = write("nook.json", nook);
    let (code, _, err) = pico(&["pointmap", nook.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("the start area has no place"), "{err}");
}

#[test]
fn run_check_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let map = dir.path().join("room.json");
    std::fs::write(&map, room(8.0, 0.0, 1.5).to_string()).unwrap();
    // A hospital without a point map: the check builds one to check the
    // workers with, and leaves nothing behind.
    let scenario = dir.path().join("room.toml");
    std::fs::write(
        &scenario,
        format!(
            "name = \"room\"\nchallenge = \"hospital\"\nmap = \"{}\"\ncabinets = [0]\n",
            map.display()
        ),
    )
    .unwrap();
    let cwd = dir.path().join("cwd");
    std::fs::create_dir(&cwd).unwrap();
    let instance = format!("chk{}", std::process::id());
    let out = Command::new(bin("pico"))
        .arg("--config-dir")
        .arg(workspace().join("config"))
        .arg("run")
        .arg(&scenario)
        .args(["--check", "--instance", &instance])
        .current_dir(&cwd)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        std::fs::read_dir(&cwd).unwrap().count(),
        0,
        "--check wrote into the folder"
    );
    let inst = pico_harness::Instance::new(&instance).unwrap();
    assert!(
        !inst.root_dir().exists(),
        "--check made the instance's directory"
    );
}

#[test]
fn a_refused_input_leaves_no_instance_directory() {
    let instance = format!("refused{}", std::process::id());
    let scenario = workspace().join("config/scenarios/escape-random.toml");
    for extra in [
        &["--localiser", "bogus"][..],
        &["--chaos", "bogus"],
        &["--check", "--set", "nowhere"],
    ] {
        let mut args = vec!["run", scenario.to_str().unwrap(), "--instance", &instance];
        args.extend_from_slice(extra);
        let (code, _, err) = pico(&args);
        assert_eq!(code, Some(2), "{extra:?}: {err}");
        let inst = pico_harness::Instance::new(&instance).unwrap();
        assert!(
            !inst.root_dir().exists(),
            "{extra:?} left {}",
            inst.root_dir().display()
        );
    }
}

#[test]
#[allow(clippy::disallowed_methods)] // real time: the waits are wall time
fn ctrl_z_on_pico_up_stops_the_whole_set_and_fg_resumes_it() {
    use std::time::Duration;
    let instance = pico_tests::fresh_instance("ctrlz");
    let up = pico_tests::up("hospital", &instance);
    let pid = up.child.id();
    let signal = |s: i32| {
        // SAFETY: kill with a pid and a valid signal.
        unsafe { libc::kill(pid as i32, s) };
    };
    signal(libc::SIGTSTP);
    std::thread::sleep(Duration::from_millis(800));
    let stopped = children_states(pid);
    assert!(
        stopped.len() >= 7 && stopped.iter().all(|s| s.1 == 'T'),
        "{stopped:?}"
    );
    signal(libc::SIGCONT);
    std::thread::sleep(Duration::from_millis(800));
    let running = children_states(pid);
    assert!(running.iter().all(|s| s.1 != 'T'), "{running:?}");
    // Nothing was taken for hung: the same workers run on.
    assert_eq!(
        running.iter().map(|s| s.0).collect::<Vec<_>>(),
        stopped.iter().map(|s| s.0).collect::<Vec<_>>()
    );
    std::thread::sleep(Duration::from_millis(1500));
    assert_eq!(
        children_states(pid).iter().map(|s| s.0).collect::<Vec<_>>(),
        stopped.iter().map(|s| s.0).collect::<Vec<_>>(),
        "a worker was restarted after the resume"
    );
    pico_tests::stop(&instance, up);
}
