//! One-way latency between two processes by payload size, 4 KB to 4 MB: the
//! harness's ports (a loaned slot written in place; a validated view read
//! where it lies) against raw iceoryx2 doing the same, side by side in one
//! run, rounds interleaved. Both block the receiver on a wait set.
//!
//! `cargo bench -p pico-harness --bench payload_latency [-- --rounds N]`
//!
//! The 4 KB payload is the 1000-beam `RawScan`, as in `scan_latency`; the
//! larger ones are byte blobs. Both variants open the service with the same
//! options (those the harness uses), loan a slot, zero it and fill it, then
//! stamp it with `CLOCK_MONOTONIC` and send; so the latency covers the
//! hand-off, the wake-up and the receive (for the harness: validation too),
//! not the writing. The receiver reads the last byte of the payload. The last
//! line is `harness/raw latency at 4 MB: X` (median of the rounds' medians).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
#![allow(clippy::disallowed_methods)] // a bench measures the wall clock on purpose

#[path = "common/blob.rs"]
mod blob;
mod common;
use blob::Blob;

use common::{Receiver, median, mono, percentile, serve_harness, serve_raw};
use iceoryx2::prelude::*;
use pico_harness::{Node, NodeArgs, Payload, Topic};
use pico_ipc_types::topics::{MAX_NODES, MAX_SUBSCRIBERS};
use pico_ipc_types::{RawScan, SCAN_BEAMS};
use std::time::Duration;

const WARMUP: usize = 100;
const PACE: Duration = Duration::from_millis(1);
/// Every subscriber queue of the bench's services (the harness's topics let
/// large samples cap it: each queued sample is a slot of shared memory).
const QUEUE: usize = 4;

/// What both variants need of a payload: where its last byte is, and how to
/// fill it.
trait Bench: Payload {
    const NAME: &'static str;
    fn fill(&mut self, seq: u64);
    fn last_byte(&self) -> u8;
}

impl Bench for RawScan {
    const NAME: &'static str = "4 KB";
    fn fill(&mut self, seq: u64) {
        self.count = SCAN_BEAMS as u32;
        for (i, r) in self.ranges_m.iter_mut().enumerate() {
            *r = 0.5 + ((i as u64 * 7919 + seq * 104_729) % 9500) as f32 * 0.001_037;
        }
    }
    fn last_byte(&self) -> u8 {
        self.ranges_m[SCAN_BEAMS - 1].to_bits() as u8
    }
}

macro_rules! blob {
    ($n:expr, $name:expr) => {
        impl Bench for Blob<{ $n }> {
            const NAME: &'static str = $name;
            fn fill(&mut self, seq: u64) {
                self.used = $n as u64;
                self.bytes.fill(seq as u8);
            }
            fn last_byte(&self) -> u8 {
                self.bytes[$n - 1]
            }
        }
    };
}
blob!(65_536, "64 KB");
blob!(1 << 20, "1 MB");
blob!(4 << 20, "4 MB");

fn topic<T>(name: &'static str) -> Topic<T> {
    Topic::new(name).buffer(QUEUE).max_buffer(QUEUE)
}

type PubSub<T> =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>;
type Events = iceoryx2::service::port_factory::event::PortFactory<ipc::Service>;

/// Raw iceoryx2: the same service options as the harness's, no harness.
fn raw_services<T: Bench>(
    instance: &str,
    name: &'static str,
) -> (iceoryx2::node::Node<ipc::Service>, PubSub<T>, Events) {
    let cfg = pico_harness::Instance::new(instance).unwrap();
    let node = NodeBuilder::new()
        .config(cfg.config())
        .create::<ipc::Service>()
        .unwrap();
    let t = topic::<T>(name);
    let service: ServiceName = name.try_into().unwrap();
    let pubsub = node
        .service_builder(&service)
        .publish_subscribe::<T>()
        .max_publishers(t.max_publishers)
        .max_subscribers(MAX_SUBSCRIBERS)
        .max_nodes(MAX_NODES)
        .history_size(t.history)
        .subscriber_max_buffer_size(t.max_buffer)
        .subscriber_max_borrowed_samples(pico_harness::BORROW_LIMIT)
        .enable_safe_overflow(true)
        .open_or_create()
        .unwrap();
    let events = node
        .service_builder(&service)
        .event()
        .max_notifiers(t.max_publishers.max(4))
        .max_listeners(MAX_SUBSCRIBERS)
        .max_nodes(MAX_NODES)
        .open_or_create()
        .unwrap();
    (node, pubsub, events)
}

/// Receiver side: prints one latency in ns per line on stdout.
fn receiver<T: Bench>(variant: &str, instance: &str, total: usize) {
    let name = "bench/payload";
    let mut sink = 0u8;
    let touch = |t: &T| sink ^= t.last_byte();
    match variant {
        "raw" => {
            let (_node, svc, ev) = raw_services::<T>(instance, name);
            let sub = svc
                .subscriber_builder()
                .buffer_size(QUEUE)
                .create()
                .unwrap();
            let listener = ev.listener_builder().create().unwrap();
            serve_raw(&sub, &listener, total, touch);
        }
        "harness" => serve_harness(instance, &topic::<T>(name), total, touch),
        other => panic!("unknown variant {other}"),
    }
    std::hint::black_box(sink);
}

/// Sender side: starts the receiver, sends, returns its latencies (sorted).
fn sender<T: Bench>(variant: &str, samples: usize) -> Vec<u64> {
    let instance = format!("bench-{}-{variant}", std::process::id());
    let name = "bench/payload";
    let total = WARMUP + samples;
    let rx = Receiver::start(
        variant,
        &instance,
        &[
            ("PICO_BENCH_SIZE", T::NAME.to_owned()),
            ("PICO_BENCH_SAMPLES", total.to_string()),
        ],
    );
    match variant {
        "raw" => {
            let (_node, svc, ev) = raw_services::<T>(&instance, name);
            let publisher = svc.publisher_builder().create().unwrap();
            let notifier = ev.notifier_builder().create().unwrap();
            std::thread::sleep(Duration::from_millis(100));
            for seq in 0..total as u64 {
                std::thread::sleep(PACE);
                let mut sample = publisher.loan_uninit().unwrap();
                // SAFETY: `T: FromZeros`: the zeroed slot is a valid `T`.
                let mut sample = unsafe {
                    sample.payload_mut().as_mut_ptr().write_bytes(0, 1);
                    sample.assume_init()
                };
                sample.payload_mut().fill(seq);
                sample.payload_mut().header_mut().stamp_ns = mono();
                sample.send().unwrap();
                notifier.notify().unwrap();
            }
        }
        "harness" => {
            let mut node = Node::new(&NodeArgs::for_tests(&instance, "bench-tx"), 0).unwrap();
            let mut publisher = node.publisher(&topic::<T>(name)).unwrap();
            std::thread::sleep(Duration::from_millis(100));
            for seq in 0..total as u64 {
                std::thread::sleep(PACE);
                let mut sample = publisher.loan().unwrap();
                sample.fill(seq);
                sample.header_mut().stamp_ns = mono();
                sample.send().unwrap();
            }
        }
        other => panic!("unknown variant {other}"),
    }
    rx.latencies(WARMUP, samples)
}

/// One size, both variants, `rounds` interleaved rounds: prints a row per
/// round and variant; returns the medians of the round medians (raw, harness).
fn size<T: Bench>(samples: usize, rounds: usize) -> (f64, f64) {
    let (mut raw, mut harness) = (Vec::new(), Vec::new());
    for round in 1..=rounds {
        for variant in ["raw", "harness"] {
            let lat = sender::<T>(variant, samples);
            let (m, p99) = (percentile(&lat, 0.5), percentile(&lat, 0.99));
            println!("| {} | {round} | {variant} | {m:.1} | {p99:.1} |", T::NAME);
            match variant {
                "raw" => raw.push(m),
                _ => harness.push(m),
            }
        }
    }
    (median(&raw), median(&harness))
}

fn main() {
    let arg = |flag: &str, default: usize| {
        let args: Vec<String> = std::env::args().collect();
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .and_then(|s| s.parse().ok())
            .unwrap_or(default)
    };
    if let Ok(role) = std::env::var("PICO_BENCH_ROLE") {
        let instance = std::env::var("PICO_BENCH_INSTANCE").unwrap();
        let total = std::env::var("PICO_BENCH_SAMPLES")
            .unwrap()
            .parse()
            .unwrap();
        match std::env::var("PICO_BENCH_SIZE").unwrap().as_str() {
            "4 KB" => receiver::<RawScan>(&role, &instance, total),
            "64 KB" => receiver::<Blob<65_536>>(&role, &instance, total),
            "1 MB" => receiver::<Blob<{ 1 << 20 }>>(&role, &instance, total),
            "4 MB" => receiver::<Blob<{ 4 << 20 }>>(&role, &instance, total),
            other => panic!("unknown size {other}"),
        }
        return;
    }
    let rounds = arg("--rounds", pico_harness::bench_size(3, 1));
    let samples = arg("--samples", pico_harness::bench_size(1000, 200));
    println!(
        "one-way latency by payload, {samples} samples per run after {WARMUP} warm-up, paced {PACE:?} after the writing; {rounds} interleaved rounds"
    );
    println!("| payload | round | variant | median µs | p99 µs |");
    println!("|---|---|---|---|---|");
    let figures = [
        ("4 KB", size::<RawScan>(samples, rounds)),
        ("64 KB", size::<Blob<65_536>>(samples, rounds)),
        ("1 MB", size::<Blob<{ 1 << 20 }>>(samples / 2, rounds)),
        ("4 MB", size::<Blob<{ 4 << 20 }>>(samples / 4, rounds)),
    ];
    println!();
    for (name, (raw, harness)) in figures {
        println!(
            "{name}: raw {raw:.1} µs, harness {harness:.1} µs, harness/raw {:.2}",
            harness / raw
        );
    }
    let (raw, harness) = figures[3].1;
    println!("harness/raw latency at 4 MB: {:.2}", harness / raw);
}
