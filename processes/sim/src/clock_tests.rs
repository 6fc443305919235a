//! The simulator's pacing on an in-memory bus, with a made-up wall clock.
#![allow(clippy::unwrap_used)] // a failed unwrap here is a failed test
#![allow(clippy::disallowed_methods)] // a made-up wall clock starts at any instant

use super::{Pacing, SimClock};
use crate::Sim;
use pico_harness::{ClockMode, Flow, MemoryBus, StopReason};
use pico_ipc_types::{BaseCommand, Header, Heartbeat, topics};
use pico_world::Scenario;
use std::path::Path;
use std::time::{Duration, Instant};

const LATE: Duration = Duration::from_millis(200);
const STARTUP: Duration = Duration::from_secs(5);

fn sim() -> Sim {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/scenarios/escape-random.toml");
    Sim::new(Scenario::load(&path, Some(3)).unwrap(), None).unwrap()
}

fn clock(mode: ClockMode, await_recorder: bool) -> (MemoryBus, SimClock) {
    let mut bus = MemoryBus::new(mode);
    let pacing = Pacing {
        late_timeout: LATE,
        startup_timeout: STARTUP,
        await_recorder,
    };
    let clock = SimClock::new(&mut bus, sim(), pacing, None).unwrap();
    (bus, clock)
}

fn command(bus: &MemoryBus, tick: u64) {
    let c = BaseCommand {
        header: Header::at(tick, 0),
        vx_mps: 0.1,
        ..Default::default()
    };
    bus.publish(&topics::BASE_COMMAND, c).unwrap();
}

fn recorded(bus: &MemoryBus, tick: u64) {
    let beat = Heartbeat {
        header: Header::at(tick, 0),
        ..Default::default()
    };
    bus.publish(&topics::RECORDER_PROGRESS, beat).unwrap();
}

/// The ticks of the scans published since the last look.
fn scans(bus: &MemoryBus) -> Vec<u64> {
    bus.take(&topics::SCAN)
        .iter()
        .map(|s| s.header.tick)
        .collect()
}

fn late_ticks(clock: SimClock) -> u64 {
    clock.finish(StopReason::Finished).unwrap().1.late_ticks
}

#[test]
fn the_clock_is_wired_as_the_ring_declares() {
    let (bus, _clock) = clock(ClockMode::Lockstep, true);
    bus.matches_spec("sim").unwrap();
}

#[test]
fn lockstep_sends_the_next_tick_as_soon_as_its_command_is_in() {
    let (bus, mut clock) = clock(ClockMode::Lockstep, false);
    let t0 = Instant::now();
    clock.on_wake(t0).unwrap();
    assert_eq!(scans(&bus), [0]);
    for tick in 0..5 {
        let now = t0 + Duration::from_millis(tick + 1);
        assert!(matches!(clock.on_wake(now).unwrap(), Flow::WaitAtMost(_)));
        assert!(scans(&bus).is_empty(), "tick {tick} waits for its command");
        command(&bus, tick);
        clock.on_wake(now).unwrap();
        assert_eq!(scans(&bus), [tick + 1]);
    }
    assert_eq!(late_ticks(clock), 0);
}

#[test]
fn lockstep_waits_the_startup_timeout_for_the_first_command_then_the_late_one() {
    let (bus, mut clock) = clock(ClockMode::Lockstep, false);
    let t0 = Instant::now();
    clock.on_wake(t0).unwrap();
    scans(&bus);
    // Starting up: well past the late timeout, nothing goes out yet, and
    // the wait asked for never runs past the start-up timeout.
    let now = t0 + STARTUP - Duration::from_millis(10);
    match clock.on_wake(now).unwrap() {
        Flow::WaitAtMost(d) => assert!(d <= Duration::from_millis(10), "{d:?}"),
        other => panic!("{other:?}"),
    }
    assert!(scans(&bus).is_empty());
    // The start-up timeout passes: tick 1 goes out without a command, late.
    let t1 = t0 + STARTUP;
    clock.on_wake(t1).unwrap();
    assert_eq!(scans(&bus), [1]);
    command(&bus, 1);
    clock.on_wake(t1).unwrap();
    assert_eq!(scans(&bus), [2]);
    // Once a command came, a missing one is waited for only the late timeout.
    clock.on_wake(t1 + LATE - Duration::from_millis(1)).unwrap();
    assert!(scans(&bus).is_empty());
    clock.on_wake(t1 + LATE).unwrap();
    assert_eq!(scans(&bus), [3]);
    assert_eq!(late_ticks(clock), 2);
}

#[test]
fn lockstep_holds_a_tick_for_the_recorder_then_gives_it_up_when_it_stays_silent() {
    let (bus, mut clock) = clock(ClockMode::Lockstep, true);
    let lag = topics::RECORDER_LAG_TICKS;
    let t0 = Instant::now();
    clock.on_wake(t0).unwrap();
    recorded(&bus, 0);
    // Tick `lag` may still go out with the recorder at tick 0.
    for tick in 0..=lag {
        command(&bus, tick);
        clock.on_wake(t0).unwrap();
    }
    assert_eq!(scans(&bus).last(), Some(&(lag + 1)));
    // The command for tick `lag` + 1 is in, but the recorder is too far behind.
    command(&bus, lag + 1);
    clock.on_wake(t0).unwrap();
    assert!(scans(&bus).is_empty(), "held for the recorder");
    recorded(&bus, 1);
    clock.on_wake(t0 + Duration::from_millis(1)).unwrap();
    assert_eq!(scans(&bus), [lag + 2], "the recorder caught up");
    // Now it stays silent: held until the late timeout, then no longer.
    command(&bus, lag + 2);
    let t1 = t0 + Duration::from_millis(2);
    clock.on_wake(t1).unwrap();
    clock.on_wake(t1 + LATE - Duration::from_millis(1)).unwrap();
    assert!(scans(&bus).is_empty());
    clock.on_wake(t1 + LATE).unwrap();
    assert_eq!(scans(&bus), [lag + 3]);
    command(&bus, lag + 3);
    clock.on_wake(t1 + LATE).unwrap();
    assert_eq!(scans(&bus), [lag + 4], "no longer waiting for it");
    // A tick held for the recorder is not a late tick.
    assert_eq!(late_ticks(clock), 0);
}

#[test]
fn real_time_keeps_the_tick_grid_and_does_not_wait_for_commands() {
    let (bus, mut clock) = clock(ClockMode::Realtime, false);
    let period = Duration::from_secs_f64(pico_ipc_types::TICK_S);
    let t0 = Instant::now();
    assert_eq!(clock.on_wake(t0).unwrap(), Flow::WaitAtMost(period));
    scans(&bus);
    // Early: wait for the rest of the period.
    let early = t0 + period / 2;
    assert_eq!(
        clock.on_wake(early).unwrap(),
        Flow::WaitAtMost(period - period / 2)
    );
    assert!(scans(&bus).is_empty());
    // A little late: the tick goes out, and the next is due on the grid.
    let slightly = t0 + period + Duration::from_millis(5);
    assert_eq!(
        clock.on_wake(slightly).unwrap(),
        Flow::WaitAtMost(2 * period - (slightly - t0))
    );
    assert_eq!(scans(&bus), [1]);
    // After a stall of several ticks: one tick, and the grid starts again.
    let stalled = t0 + 10 * period;
    assert_eq!(clock.on_wake(stalled).unwrap(), Flow::WaitAtMost(period));
    assert_eq!(scans(&bus), [2]);
    assert_eq!(late_ticks(clock), 0);
}
