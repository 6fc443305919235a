//! Each input policy of [`crate::stage`], on the in-memory transport.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use super::*;
use crate::MemoryBus;
use ClockMode::{Lockstep, Realtime};
use pico_ipc_types::{Header, MissionGoal, Odometry, Pose, RawScan, SupervisorAlert, topics};

fn at<T: Payload>(tick: u64) -> T {
    let mut s = T::new_zeroed();
    *s.header_mut() = Header::at(tick, tick * 33_333_333);
    s
}

fn ticks<T: Payload>(stage: &mut Stage<T>) -> Vec<u64> {
    let mut out = Vec::new();
    while let Some((t, _)) = stage.next_tick().unwrap() {
        out.push(t);
    }
    out
}

#[test]
fn every_trigger_sample_is_a_tick_in_order_and_a_repeated_one_is_skipped() {
    let mut bus = MemoryBus::new(Lockstep);
    let mut stage = Stage::every(&mut bus, &topics::POSE).unwrap();
    for t in [4, 5, 6] {
        bus.publish(&topics::POSE, at::<Pose>(t)).unwrap();
    }
    assert_eq!(ticks(&mut stage), vec![4, 5, 6]);
    // A restarted upstream sends tick 6 again, then goes on.
    bus.publish(&topics::POSE, at::<Pose>(6)).unwrap();
    bus.publish(&topics::POSE, at::<Pose>(7)).unwrap();
    assert_eq!(ticks(&mut stage), vec![7]);
    assert_eq!(stage.last(), Some(7));
}

#[test]
fn a_newest_trigger_serves_the_present_only() {
    let mut bus = MemoryBus::new(Realtime);
    let mut stage = Stage::newest(&mut bus, &topics::POSE).unwrap();
    for t in [1, 2, 3] {
        bus.publish(&topics::POSE, at::<Pose>(t)).unwrap();
    }
    assert_eq!(ticks(&mut stage), vec![3]);
    assert!(ticks(&mut stage).is_empty());
}

#[test]
fn a_trigger_kept_by_a_filter_starts_ticks_only_with_what_it_accepts() {
    let mut bus = MemoryBus::new(Lockstep);
    let mut stage = Stage::every(&mut bus, &topics::POSE)
        .unwrap()
        .keeping(|p: &Pose| p.generation == 2);
    for (t, g) in [(1, 1), (2, 2), (3, 1), (4, 2)] {
        let mut p = at::<Pose>(t);
        p.generation = g;
        bus.publish(&topics::POSE, p).unwrap();
    }
    assert_eq!(ticks(&mut stage), vec![2, 4]);
}

#[test]
fn lockstep_holds_a_tick_until_a_same_tick_input_reaches_it_real_time_does_not() {
    for clock in [Lockstep, Realtime] {
        let mut bus = MemoryBus::new(clock);
        let mut stage = Stage::newest(&mut bus, &topics::SCAN).unwrap();
        let odometry = stage
            .latest(&mut bus, &topics::ODOMETRY, Wake::Quiet)
            .unwrap();
        // Nothing of the odometry yet: no tick in either mode.
        bus.publish(&topics::SCAN, at::<RawScan>(1)).unwrap();
        assert!(ticks(&mut stage).is_empty(), "{clock:?}");
        bus.publish(&topics::ODOMETRY, at::<Odometry>(1)).unwrap();
        assert_eq!(ticks(&mut stage), vec![1], "{clock:?}");
        // The scan of tick 2 before its odometry: lockstep waits for it, real
        // time goes on with the odometry of tick 1.
        bus.publish(&topics::SCAN, at::<RawScan>(2)).unwrap();
        let got = ticks(&mut stage);
        match clock {
            Lockstep => {
                assert!(got.is_empty());
                bus.publish(&topics::ODOMETRY, at::<Odometry>(2)).unwrap();
                assert_eq!(ticks(&mut stage), vec![2]);
                assert_eq!(odometry.get().unwrap().header.tick, 2);
            }
            Realtime => {
                assert_eq!(got, vec![2]);
                assert_eq!(odometry.get().unwrap().header.tick, 1);
            }
        }
    }
}

#[test]
fn a_tick_a_cut_recording_holds_only_half_of_is_never_handled_the_next_whole_one_is() {
    let mut bus = MemoryBus::new(Lockstep);
    let mut stage = Stage::newest(&mut bus, &topics::SCAN).unwrap();
    let _odometry = stage
        .latest(&mut bus, &topics::ODOMETRY, Wake::Quiet)
        .unwrap();
    bus.publish(&topics::SCAN, at::<RawScan>(5)).unwrap();
    assert!(ticks(&mut stage).is_empty());
    bus.publish(&topics::ODOMETRY, at::<Odometry>(6)).unwrap();
    bus.publish(&topics::SCAN, at::<RawScan>(6)).unwrap();
    assert_eq!(ticks(&mut stage), vec![6]);
}

#[test]
fn in_order_inputs_hand_out_every_sample_up_to_or_before_the_tick() {
    let mut bus = MemoryBus::new(Lockstep);
    let mut stage = Stage::newest(&mut bus, &topics::SCAN).unwrap();
    let gated = stage
        .in_order(&mut bus, &topics::ODOMETRY, Need::OfTick)
        .unwrap();
    for t in [1, 2, 3] {
        bus.publish(&topics::ODOMETRY, at::<Odometry>(t)).unwrap();
    }
    bus.publish(&topics::SCAN, at::<RawScan>(2)).unwrap();
    assert_eq!(ticks(&mut stage), vec![2]);
    let mut fed = Vec::new();
    while let Some(o) = gated.next_up_to(2) {
        fed.push(o.header.tick);
    }
    assert_eq!(fed, vec![1, 2]);
    // Tick 4 waits for the odometry of tick 4; 3 is kept for it.
    bus.publish(&topics::SCAN, at::<RawScan>(4)).unwrap();
    assert!(ticks(&mut stage).is_empty());
    bus.publish(&topics::ODOMETRY, at::<Odometry>(4)).unwrap();
    assert_eq!(ticks(&mut stage), vec![4]);
    assert_eq!(gated.next_before(4).map(|o| o.header.tick), Some(3));
    assert!(gated.next_before(4).is_none());
    assert_eq!(gated.next_up_to(4).map(|o| o.header.tick), Some(4));
}

#[test]
fn an_input_that_needs_nothing_never_holds_a_tick_back() {
    let mut bus = MemoryBus::new(Lockstep);
    let mut stage = Stage::newest(&mut bus, &topics::SCAN).unwrap();
    let odometry = stage
        .in_order(&mut bus, &topics::ODOMETRY, Need::Nothing)
        .unwrap();
    bus.publish(&topics::SCAN, at::<RawScan>(9)).unwrap();
    assert_eq!(ticks(&mut stage), vec![9]);
    assert!(odometry.next_before(9).is_none());
}

#[test]
fn a_goal_published_just_before_a_pose_is_the_one_its_tick_reads() {
    let mut bus = MemoryBus::new(Lockstep);
    let mut poses = Stage::every(&mut bus, &topics::POSE).unwrap();
    let goals = poses
        .previous(&mut bus, &topics::GOAL, 16, Wake::Quiet, Need::Nothing)
        .unwrap();
    // The first pose comes before any goal: it is answered all the same.
    bus.publish(&topics::POSE, at::<Pose>(1)).unwrap();
    assert_eq!(poses.next_tick().unwrap().map(|(t, _)| t), Some(1));
    assert!(goals.for_tick(1).is_none());
    bus.publish(&topics::GOAL, at::<MissionGoal>(1)).unwrap();
    bus.publish(&topics::POSE, at::<Pose>(2)).unwrap();
    let (tick, _) = poses.next_tick().unwrap().unwrap();
    assert_eq!(goals.for_tick(tick).unwrap().header.tick, 1);
}

#[test]
fn a_late_wake_up_still_answers_each_tick_with_the_goal_of_the_tick_before() {
    let mut bus = MemoryBus::new(Lockstep);
    let mut poses = Stage::every(&mut bus, &topics::POSE).unwrap();
    let goals = poses
        .previous(&mut bus, &topics::GOAL, 16, Wake::Quiet, Need::Nothing)
        .unwrap();
    // Everything of ticks 5 to 8 came in before the stage woke.
    for t in 5..=8 {
        bus.publish(&topics::GOAL, at::<MissionGoal>(t - 1))
            .unwrap();
        bus.publish(&topics::POSE, at::<Pose>(t)).unwrap();
    }
    let mut answered = Vec::new();
    while let Some((t, _)) = poses.next_tick().unwrap() {
        answered.push((t, goals.for_tick(t).unwrap().header.tick));
    }
    assert_eq!(answered, vec![(5, 4), (6, 5), (7, 6), (8, 7)]);
}

#[test]
fn a_backward_edge_that_gates_waits_for_the_tick_before() {
    let mut bus = MemoryBus::new(Lockstep);
    let mut poses = Stage::newest(&mut bus, &topics::POSE).unwrap();
    let routes = poses
        .previous(&mut bus, &topics::GOAL, 4, Wake::Wakes, Need::OfTickBefore)
        .unwrap();
    bus.publish(&topics::GOAL, at::<MissionGoal>(2)).unwrap();
    bus.publish(&topics::POSE, at::<Pose>(4)).unwrap();
    assert!(poses.next_tick().unwrap().is_none());
    // The answer of tick 3 wakes the stage, which takes tick 4 now.
    bus.publish(&topics::GOAL, at::<MissionGoal>(3)).unwrap();
    assert!(bus.take_woken());
    assert_eq!(poses.next_tick().unwrap().map(|(t, _)| t), Some(4));
    assert_eq!(routes.for_tick(4).unwrap().header.tick, 3);
}

#[test]
fn queued_inputs_are_each_taken_once() {
    let mut bus = MemoryBus::new(Lockstep);
    let mut stage = Stage::newest(&mut bus, &topics::SCAN).unwrap();
    let seeds = stage.queue(&mut bus, &topics::POSE).unwrap();
    bus.publish(&topics::POSE, at::<Pose>(1)).unwrap();
    bus.publish(&topics::POSE, at::<Pose>(2)).unwrap();
    bus.publish(&topics::SCAN, at::<RawScan>(3)).unwrap();
    assert_eq!(ticks(&mut stage), vec![3]);
    assert_eq!(seeds.next().map(|p| p.header.tick), Some(1));
    assert_eq!(seeds.next().map(|p| p.header.tick), Some(2));
    assert!(seeds.next().is_none());
}

#[test]
fn a_stamped_input_acts_at_its_stamp_plus_the_delay_whenever_it_came() {
    let mut bus = MemoryBus::new(Lockstep);
    let mut stage = Stage::newest(&mut bus, &topics::SCAN).unwrap();
    let alerts = stage.stamped(&mut bus, &topics::ALERT, 15).unwrap();
    let mut due = Vec::new();
    for t in 100..=120u64 {
        if t == 103 {
            bus.publish(&topics::ALERT, at::<SupervisorAlert>(100))
                .unwrap();
        }
        bus.publish(&topics::SCAN, at::<RawScan>(t)).unwrap();
        for (tick, _) in std::iter::from_fn(|| stage.next_tick().unwrap()) {
            due.extend(alerts.due(tick).iter().map(|a| (tick, a.header.tick)));
        }
    }
    assert_eq!(due, vec![(115, 100)]);
    // One that comes after the tick it was due at acts at once.
    bus.publish(&topics::ALERT, at::<SupervisorAlert>(90))
        .unwrap();
    bus.publish(&topics::SCAN, at::<RawScan>(121)).unwrap();
    let (tick, _) = stage.next_tick().unwrap().unwrap();
    assert_eq!(alerts.due(tick).len(), 1);
}

#[test]
fn quiet_inputs_never_wake_the_stage_waking_ones_do() {
    let mut bus = MemoryBus::new(Lockstep);
    let mut stage = Stage::newest(&mut bus, &topics::SCAN).unwrap();
    let _quiet = stage
        .latest(&mut bus, &topics::ODOMETRY, Wake::Quiet)
        .unwrap();
    let _waking = stage.latest(&mut bus, &topics::POSE, Wake::Wakes).unwrap();
    assert!(!bus.take_woken());
    bus.publish(&topics::ODOMETRY, at::<Odometry>(1)).unwrap();
    assert!(!bus.take_woken());
    bus.publish(&topics::POSE, at::<Pose>(1)).unwrap();
    assert!(bus.take_woken());
    bus.publish(&topics::SCAN, at::<RawScan>(1)).unwrap();
    assert!(bus.take_woken());
    assert_eq!(ticks(&mut stage), vec![1]);
}

#[test]
fn a_corrupt_sample_is_never_handed_to_a_stage() {
    let mut bus = MemoryBus::new(Lockstep);
    let mut stage = Stage::every(&mut bus, &topics::ODOMETRY).unwrap();
    let mut bad = at::<Odometry>(1);
    bad.x_m = f64::NAN;
    bus.publish(&topics::ODOMETRY, bad).unwrap();
    bus.publish(&topics::ODOMETRY, at::<Odometry>(2)).unwrap();
    assert_eq!(ticks(&mut stage), vec![2]);
}

#[test]
fn the_memory_transport_keeps_history_for_a_late_subscriber_and_drops_the_oldest_when_full() {
    let mut bus = MemoryBus::new(Lockstep);
    let mut early = bus.subscribe(&topics::SCAN).unwrap();
    for t in 1..=6 {
        bus.publish(&topics::SCAN, at::<RawScan>(t)).unwrap();
    }
    // The queue holds the topic's buffer (4): ticks 1 and 2 are gone.
    let mut got = Vec::new();
    while let Some(s) = early.receive().unwrap() {
        got.push(s.header.tick);
    }
    assert_eq!(got, vec![3, 4, 5, 6]);
    // A subscriber that comes now gets the history (1 sample).
    let mut late = bus.subscribe(&topics::SCAN).unwrap();
    assert_eq!(late.receive().unwrap().map(|s| s.header.tick), Some(6));
    assert!(late.receive().unwrap().is_none());
    // And what a stage published can be read back, stamped.
    let mut out = bus.publisher(&topics::SCAN).unwrap();
    out.publish(at::<RawScan>(7)).unwrap();
    let all = bus.take(&topics::SCAN);
    assert_eq!(all.len(), 7);
    assert_eq!(
        all.last().map(|s| (s.header.tick, s.header.seq)),
        Some((7, 1))
    );
}
