//! End-to-end tests of the harness with real processes (issue 2).
// Tests measure wall time to report it, never to decide robot behaviour.
#![allow(clippy::disallowed_methods)]

use pico_tests::{Proc, field, fresh_instance};
use std::time::{Duration, Instant};

const WATCHDOG: Duration = Duration::from_secs(10);

#[test]
fn two_processes_exchange_whole_samples_in_a_fresh_instance() {
    let instance = fresh_instance("pair");
    let mut listener = Proc::start("pico-probe", &instance, &["listen", "--count", "20"]);
    // Started after the listener: every sample must arrive.
    let mut talker = Proc::start(
        "pico-probe",
        &instance,
        &["talk", "--rate-hz", "200", "--count", "100"],
    );
    let mut ticks = Vec::new();
    while let Some(line) = listener.line(WATCHDOG) {
        assert!(line.ends_with("whole=true"), "{line}");
        ticks.push(field(&line, "tick").expect("tick"));
    }
    assert_eq!(ticks.len(), 20, "the listener prints exactly its count");
    assert!(
        ticks.windows(2).all(|w| w[1] > w[0]),
        "ticks increase: {ticks:?}"
    );
    assert!(listener.wait(WATCHDOG).is_some_and(|s| s.success()));
    assert!(talker.wait(WATCHDOG).is_some_and(|s| s.success()));
}

#[test]
fn instances_with_the_same_service_names_stay_isolated() {
    let a = fresh_instance("iso-a");
    let b = fresh_instance("iso-b");
    let listener = Proc::start("pico-probe", &a, &["listen"]);
    // Same services, other instance: nothing of it may reach `a`.
    let _noise = Proc::start(
        "pico-probe",
        &b,
        &["talk", "--rate-hz", "200", "--first-tick", "1"],
    );
    joined(&b);
    let _own = Proc::start(
        "pico-probe",
        &a,
        &["talk", "--rate-hz", "200", "--first-tick", "500000"],
    );
    for _ in 0..30 {
        let line = listener
            .line(WATCHDOG)
            .expect("the listener hears its own instance");
        let tick = field(&line, "tick").expect("tick");
        assert!(
            tick >= 500_000,
            "a sample of the other instance leaked: {line}"
        );
    }
}

#[test]
fn a_killed_publisher_is_replaced_and_the_subscriber_resumes() {
    let instance = fresh_instance("kill");
    let listener = Proc::start("pico-probe", &instance, &["listen"]);
    let first = Proc::start("pico-probe", &instance, &["talk", "--rate-hz", "200"]);
    listener
        .line_where(WATCHDOG, |l| field(l, "tick").is_some_and(|t| t >= 10))
        .expect("samples of the first publisher");
    first.signal(libc::SIGKILL);
    drop(first);
    // The replacement's node creation cleans the dead node up; it reopens the
    // services with the same types and publishes from tick 1_000_000.
    let mut second = Proc::start(
        "pico-probe",
        &instance,
        &[
            "talk",
            "--rate-hz",
            "200",
            "--first-tick",
            "1000000",
            "--count",
            "2000",
        ],
    );
    let resumed = listener.line_where(WATCHDOG, |l| {
        field(l, "tick").is_some_and(|t| t >= 1_000_000)
    });
    let resumed = resumed.expect("the subscriber resumes with the replacement's samples");
    assert!(resumed.ends_with("whole=true"), "{resumed}");
    assert_eq!(field(&resumed, "pid"), Some(second.child.id() as u64));
    second.signal(libc::SIGTERM);
    assert!(
        second.wait(WATCHDOG).is_some_and(|s| s.success()),
        "the replacement ran without error"
    );
}

#[test]
fn sigterm_stops_a_process_blocked_on_its_inputs_with_status_zero() {
    for signal in [libc::SIGTERM, libc::SIGINT] {
        let instance = fresh_instance("term");
        let mut listener = Proc::start("pico-probe", &instance, &["listen"]);
        // Once it has joined the instance, it waits for inputs.
        joined(&instance);
        let sent = Instant::now();
        listener.signal(signal);
        let status = listener
            .wait(WATCHDOG)
            .expect("the process stops on the signal");
        eprintln!("signal {signal}: exited after {:?}", sent.elapsed());
        assert!(status.success(), "exit status {status:?}");
    }
}

/// Waits (bounded by the watchdog) until a process has joined `instance`:
/// its node and ports are in shared memory.
fn joined(instance: &str) {
    let Ok(inst) = pico_harness::Instance::new(instance) else {
        panic!("a test instance name is valid: {instance}");
    };
    let t0 = Instant::now();
    while inst.shm_entries().len() < 3 {
        assert!(t0.elapsed() < WATCHDOG, "nothing joined {instance}");
        std::thread::sleep(Duration::from_millis(5));
    }
}
