//! Hot swap of the localiser while PICO drives (issue 9): the whole hospital
//! set under the supervisor, the replacement started beside the running
//! localiser, the consumers moving over to it, the old one stopped.
#![allow(clippy::unwrap_used, clippy::expect_used)] // failed expectations are failed tests
#![allow(clippy::disallowed_methods)] // tests bound their waits by wall time

use pico_tests::{Proc, fresh_instance, pico, run_scenario, workspace};
use pico_world::report::{Outcome, Report, SwapAttempt, SwapResult};
use std::time::{Duration, Instant};

/// The run's one swap attempt, from `from` to `to`, ended as `result`.
fn the_attempt<'a>(r: &'a Report, from: &str, to: &str, result: SwapResult) -> &'a SwapAttempt {
    let tried = &r.swap_attempts;
    assert_eq!(tried.len(), 1, "{tried:?}");
    let t = &tried[0];
    assert_eq!(
        (t.from.as_str(), t.to.as_str(), t.result),
        (from, to, result)
    );
    t
}

#[test]
fn corners_to_particles_in_the_middle_of_a_drive_keeps_the_pose_stream_whole() {
    // Tick 1500 (50 s) is on the way from cabinet 0 to cabinet 1.
    let run = run_scenario("hospital-2019-final.toml", &["--swap-at", "1500=particles"]);
    let r = &run.report;
    assert_eq!(r.outcome, Outcome::Success, "{r:#?}\n{}", run.stdout);
    assert_eq!(r.bumps, 0);
    let swaps = &r.swaps;
    assert_eq!(swaps.len(), 1, "{swaps:?}");
    assert_eq!(swaps[0].from, "corners");
    assert_eq!(swaps[0].to, "particles");
    assert!(swaps[0].gap_ticks <= 1, "{swaps:?}");
    assert!(swaps[0].tick >= 1500);
    // The supervisor's side of it: one attempt, done.
    let tried = the_attempt(r, "corners", "particles", SwapResult::Done);
    assert!(tried.text.contains("(generation 2)"), "{tried:?}");
    assert!(tried.tick >= 1500 && tried.tick <= swaps[0].tick + 30);
    assert!(r.localisation_rms_m.unwrap() < 0.05, "{r:#?}");
}

#[test]
fn a_replacement_that_crashes_on_start_is_rolled_back_and_the_run_succeeds() {
    // The hospital set, but a replacement localiser (the only one started
    // with --live-seed) exits at once.
    let dir = tempfile::tempdir().unwrap();
    let set = std::fs::read_to_string(workspace().join("config/sets/hospital.toml")).unwrap();
    let localiser = pico_tests::bin("pico-localiser").display().to_string();
    let wrapper = format!(
        "binary = \"/bin/sh\"\nruns = \"pico-localiser\"\nargs = [\"-c\", \"case \\\"$*\\\" in *--live-seed*) exit 1;; esac; exec {localiser} \\\"$@\\\"\", \"localiser\", \"--variant\""
    );
    let set = set.replace(
        "binary = \"pico-localiser\"\nargs = [\"--variant\"",
        &wrapper,
    );
    assert!(set.contains("/bin/sh"), "{set}");
    let set_path = dir.path().join("hospital-crashing-swap.toml");
    std::fs::write(&set_path, set).unwrap();
    let run = run_scenario(
        "hospital-2019-final.toml",
        &[
            "--set",
            set_path.to_str().unwrap(),
            "--swap-at",
            "1500=particles",
        ],
    );
    let r = &run.report;
    assert_eq!(r.outcome, Outcome::Success, "{r:#?}\n{}", run.stdout);
    assert_eq!(r.bumps, 0);
    assert_eq!(r.swaps, vec![]);
    let tried = the_attempt(r, "corners", "particles", SwapResult::RolledBack);
    assert!(tried.text.contains("corners kept"), "{tried:?}");
}

#[test]
fn pico_swap_on_a_running_set_and_pico_status_names_the_localiser() {
    let instance = fresh_instance("swap");
    let config = workspace().join("config").display().to_string();
    let mut up = Proc::start_raw(
        "pico",
        &[
            "--config-dir",
            &config,
            "up",
            "hospital",
            "--instance",
            &instance,
        ],
    );
    let status = || pico_tests::status(&instance);
    let t0 = Instant::now();
    while pico_tests::try_status(&instance)
        .map_or(true, |s| s.localiser() != Some(("corners", 1, "tracking")))
    {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "{:?}",
            pico_tests::try_status(&instance)
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let (code, out, err) = pico(&["swap", "localiser", "particles", "--instance", &instance]);
    assert_eq!(code, Some(0), "{out}{err}");
    assert!(
        out.contains("swapped the localiser corners → particles (generation 2)"),
        "{out}"
    );
    let s = status();
    assert!(
        s.localiser()
            .is_some_and(|(v, g, _)| (v, g) == ("particles", 2)),
        "{s}"
    );
    // A freshly built binary of the same variant swaps in the same way.
    let (code, out, err) = pico(&["swap", "localiser", "particles", "--instance", &instance]);
    assert_eq!(code, Some(0), "{out}{err}");
    assert!(out.contains("(generation 3)"), "{out}");
    // A bad variant is refused with the reason, and the running one kept.
    let (code, _, err) = pico(&["swap", "localiser", "nonsense", "--instance", &instance]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("rolled back") && err.contains("particles kept"),
        "{err}"
    );
    assert!(
        status()
            .localiser()
            .is_some_and(|(v, g, _)| (v, g) == ("particles", 3))
    );
    let (code, _, err) = pico(&["stop", "--instance", &instance]);
    assert_eq!(code, Some(0), "{err}");
    assert!(up.wait(Duration::from_secs(10)).is_some(), "pico up ended");
}

#[test]
fn an_unknown_localiser_variant_is_refused_before_anything_starts() {
    let sc = workspace().join("config/scenarios/hospital-2019-final.toml");
    let (code, out, err) = pico(&["run", sc.to_str().unwrap(), "--localiser", "magic"]);
    assert_eq!(code, Some(2), "{out}{err}");
    assert!(
        err.contains("--localiser magic: expected one of odometry, corners, particles"),
        "{err}"
    );
}

#[test]
fn a_chaos_swap_is_in_the_report_as_a_chaos_action_and_a_swap_attempt() {
    // Chaos swaps the escape room's odometry localiser for particles,
    // which is given no map: it exits, the swap is rolled back, and the
    // run goes on with odometry.
    let run = run_scenario(
        "escape-2019.toml",
        &["--set", "escape-wall-follower", "--chaos", "swap:at=2s"],
    );
    let r = &run.report;
    assert_eq!(r.outcome, Outcome::Success, "{r:#?}\n{}", run.stdout);
    assert_eq!(r.chaos.len(), 1, "{:?}", r.chaos);
    let c = &r.chaos[0];
    assert_eq!((c.kind.as_str(), c.worker.as_str()), ("swap", ""));
    assert!(
        c.text.contains("swapping the localiser to particles"),
        "{c:?}"
    );
    let tried = the_attempt(r, "odometry", "particles", SwapResult::RolledBack);
    assert!(tried.tick >= c.tick, "{tried:?} {c:?}");
    assert!(tried.text.contains("odometry kept"), "{tried:?}");
    assert_eq!(r.swaps, vec![]);
}
