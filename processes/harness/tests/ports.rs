//! The harness's ports over real iceoryx2: a loaned slot is written in place
//! and read where it lies; corrupt samples are never handed out; the borrow
//! limit is an error, not a panic.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use pico_harness::{BORROW_LIMIT, Node, NodeArgs, Received};
use pico_ipc_types::{Header, RawScan, SCAN_BEAMS, Topic};

fn instance(tag: &str) -> String {
    format!("ports-{tag}-{}", std::process::id())
}

/// A node that publishes and one that subscribes, in one instance.
fn pair(tag: &str) -> (Node, Node) {
    let name = instance(tag);
    let tx = Node::new(&NodeArgs::for_tests(&name, "tx"), 0).unwrap();
    let rx = Node::new(&NodeArgs::for_tests(&name, "rx"), 0).unwrap();
    (tx, rx)
}

fn topic(name: &'static str) -> Topic<RawScan> {
    Topic::new(name).buffer(8).max_buffer(8)
}

#[test]
fn a_loaned_sample_is_written_once_and_read_where_it_lies() {
    let (mut tx, mut rx) = pair("inplace");
    let t = topic("test/inplace");
    let mut publisher = tx.publisher(&t).unwrap();
    let mut subscriber = rx.subscribe(&t).unwrap();
    let mut slot = publisher.loan().unwrap();
    // The slot starts as zeros, whatever the segment held before.
    assert!(slot.ranges_m.iter().all(|&r| r == 0.0));
    slot.header = Header::at(7, 123);
    slot.count = SCAN_BEAMS as u32;
    slot.ranges_m[999] = 4.5;
    assert_eq!(slot.send().unwrap(), 1);
    let got: Received<RawScan> = subscriber.receive().unwrap().unwrap();
    assert_eq!((got.header.tick, got.header.stamp_ns), (7, 123));
    assert_eq!(got.header.seq, 1, "the harness stamps the sequence number");
    assert_eq!(got.ranges_m[999], 4.5);
    // The view and `latest` are the sample itself, not copies of it.
    let latest = subscriber.latest().unwrap();
    assert!(std::ptr::eq(latest, &*got));
    assert!(subscriber.receive().unwrap().is_none());
}

#[test]
fn a_corrupt_sample_is_never_handed_out_and_an_unsent_loan_publishes_nothing() {
    let (mut tx, mut rx) = pair("corrupt");
    let t = topic("test/corrupt");
    let mut publisher = tx.publisher(&t).unwrap();
    let mut subscriber = rx.subscribe(&t).unwrap();
    let mut bad = publisher.loan().unwrap();
    bad.count = SCAN_BEAMS as u32 + 1;
    bad.send().unwrap();
    drop(publisher.loan().unwrap());
    let mut good = publisher.loan().unwrap();
    good.header.tick = 2;
    good.angle_min_rad = f32::NAN;
    good.send().unwrap();
    let mut fine = publisher.loan().unwrap();
    fine.header.tick = 3;
    fine.send().unwrap();
    // The count over capacity and the NaN geometry are dropped; the dropped
    // loan never arrives; the valid one does.
    let got = subscriber.receive().unwrap().unwrap();
    assert_eq!(got.header.tick, 3);
    assert_eq!(got.header.seq, 3, "three samples were sent");
    assert!(subscriber.receive().unwrap().is_none());
}

#[test]
fn views_may_be_kept_up_to_the_borrow_limit_then_an_error_says_so() {
    let (mut tx, mut rx) = pair("borrow");
    let t = topic("test/borrow");
    let mut publisher = tx.publisher(&t).unwrap();
    let mut subscriber = rx.subscribe(&t).unwrap();
    for tick in 0..=BORROW_LIMIT as u64 {
        let mut s = publisher.loan().unwrap();
        s.header.tick = tick;
        s.send().unwrap();
    }
    // `latest` shares its borrow with the newest view kept.
    let mut kept = Vec::new();
    for tick in 0..BORROW_LIMIT as u64 {
        let r = subscriber.receive().unwrap().unwrap();
        assert_eq!(r.header.tick, tick);
        kept.push(r);
    }
    let err = subscriber.receive().unwrap_err().to_string();
    assert!(err.contains("test/borrow"), "{err}");
    // Copied out, the views go back and the queue moves on.
    let copies: Vec<RawScan> = kept.drain(..).map(|r| *r).collect();
    assert_eq!(copies.len(), BORROW_LIMIT);
    let r = subscriber.receive().unwrap().unwrap();
    assert_eq!(r.header.tick, BORROW_LIMIT as u64);
}

#[test]
fn a_quiet_subscriber_gets_every_sample_without_a_listener() {
    let (mut tx, mut rx) = pair("quiet");
    let t = topic("test/quiet");
    let mut publisher = tx.publisher(&t).unwrap();
    let mut quiet = rx.subscribe_quiet(&t).unwrap();
    assert!(!quiet.topic().wakes);
    for tick in 1..=3 {
        let mut s = RawScan::new(Header::at(tick, 0));
        s.count = 1;
        publisher.publish(s).unwrap();
    }
    assert!(quiet.refresh().unwrap());
    assert_eq!(quiet.latest().unwrap().header.tick, 3);
}

#[path = "../benches/common/blob.rs"]
mod blob;

/// A 4 MB sample through the real ports on a thread with a 1 MB stack: no
/// frame on the shared-memory path holds a sample (one did, once, for the
/// in-memory transport's sake, and overflowed the stack).
#[test]
fn a_4_mb_sample_travels_without_ever_being_on_the_stack() {
    type Big = blob::Blob<{ 4 << 20 }>;
    let run = || {
        let (mut tx, mut rx) = pair("big");
        let t: Topic<Big> = Topic::new("test/big").buffer(2).max_buffer(2);
        let mut publisher = tx.publisher(&t).unwrap();
        let mut subscriber = rx.subscribe(&t).unwrap();
        for tick in 1..=3u64 {
            let mut slot = publisher.loan().unwrap();
            slot.header = Header::at(tick, 0);
            slot.used = 4 << 20;
            slot.bytes[(4 << 20) - 1] = tick as u8;
            slot.send().unwrap();
            let got = subscriber.receive().unwrap().expect("the sample arrived");
            assert_eq!(
                (got.header.tick, got.bytes[(4 << 20) - 1]),
                (tick, tick as u8)
            );
        }
    };
    std::thread::Builder::new()
        .stack_size(1 << 20)
        .spawn(run)
        .unwrap()
        .join()
        .unwrap();
}
