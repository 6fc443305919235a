//! One-way latency of the 1000-beam scan between two processes, and the
//! sender's CPU cost per sample: raw iceoryx2, the harness, and a Unix socket
//! carrying serde_json. All three block the receiver in the kernel (no spinning),
//! as pico's processes do.
//!
//! `cargo bench -p pico-harness --bench scan_latency [-- --samples N]`
//!
//! The bench re-executes itself as the receiver (`PICO_BENCH_ROLE`). The sender
//! stamps each sample with `CLOCK_MONOTONIC` just before handing it to the
//! transport; the receiver takes the difference once the payload is usable
//! (after validation and copy-out for the harness, after parsing for JSON).
//! Samples are paced 1 ms apart so every receive is a wake-up from sleep.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
#![allow(clippy::disallowed_methods)] // a bench measures the wall clock on purpose

use iceoryx2::prelude::*;
use pico_harness::{Node, NodeArgs};
use pico_ipc_types::{Header, RawScan, SCAN_BEAMS, topics};
use std::io::{Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::time::Duration;

mod common;
use common::{Receiver, median, mono, percentile, serve_harness, serve_raw, thread_cpu};

const WARMUP: usize = 200;
const PACE: Duration = Duration::from_millis(1);

/// The CPU time one `thread_cpu()` read itself costs (median of back-to-back
/// reads); subtracted from every per-sample CPU figure.
fn clock_overhead_ns() -> u64 {
    let mut d: Vec<u64> = (0..2000)
        .map(|_| {
            let a = thread_cpu();
            thread_cpu() - a
        })
        .collect();
    d.sort_unstable();
    d[d.len() / 2]
}

/// A scan with realistic, varied ranges (so JSON carries realistic digits).
fn scan(seq: u64) -> RawScan {
    let mut s = RawScan::new(Header::at(seq, 0));
    s.count = SCAN_BEAMS as u32;
    for (i, r) in s.ranges_m.iter_mut().enumerate() {
        *r = 0.5 + ((i as u64 * 7919 + seq * 104_729) % 9500) as f32 * 0.001_037;
    }
    s
}

#[derive(serde::Serialize, serde::Deserialize)]
struct JsonScan {
    seq: u64,
    tick: u64,
    stamp_ns: u64,
    angle_min_rad: f32,
    angle_increment_rad: f32,
    ranges_m: Vec<f32>,
}

type RawScanService =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, RawScan, ()>;
type RawEventService = iceoryx2::service::port_factory::event::PortFactory<ipc::Service>;

/// The plain iceoryx2 node and services of the "raw" variant, in `instance`
/// (no harness: the baseline the harness is compared against).
fn raw_services(
    instance: &str,
) -> (
    iceoryx2::node::Node<ipc::Service>,
    RawScanService,
    RawEventService,
) {
    let cfg = pico_harness::Instance::new(instance).unwrap();
    let node = NodeBuilder::new()
        .config(cfg.config())
        .create::<ipc::Service>()
        .unwrap();
    let name: ServiceName = "bench/scan".try_into().unwrap();
    let svc = node
        .service_builder(&name)
        .publish_subscribe::<RawScan>()
        .open_or_create()
        .unwrap();
    let ev = node
        .service_builder(&name)
        .event()
        .open_or_create()
        .unwrap();
    (node, svc, ev)
}

/// Receiver side: prints one latency in ns per line on stdout.
fn receiver(variant: &str, instance: &str, samples: usize) {
    let total = WARMUP + samples;
    match variant {
        "raw" => {
            let (_node, svc, ev) = raw_services(instance);
            let sub = svc.subscriber_builder().create().unwrap();
            let listener = ev.listener_builder().create().unwrap();
            serve_raw(&sub, &listener, total, |_| {});
        }
        "harness" => serve_harness(instance, &topics::SCAN, total, |_| {}),
        "json" => {
            let mut out = std::io::stdout().lock();
            let path = format!("/tmp/pico-bench-{instance}.sock");
            let _ = std::fs::remove_file(&path);
            let listener = UnixListener::bind(&path).unwrap();
            writeln!(out, "ready").unwrap();
            out.flush().unwrap();
            let (mut stream, _) = listener.accept().unwrap();
            let mut buf = Vec::new();
            for _ in 0..total {
                let mut len = [0u8; 4];
                stream.read_exact(&mut len).unwrap();
                buf.resize(u32::from_le_bytes(len) as usize, 0);
                stream.read_exact(&mut buf).unwrap();
                let s: JsonScan = serde_json::from_slice(&buf).unwrap();
                assert_eq!(s.ranges_m.len(), SCAN_BEAMS);
                writeln!(out, "{}", mono() - s.stamp_ns).unwrap();
            }
            let _ = std::fs::remove_file(&path);
            out.flush().unwrap();
        }
        other => panic!("unknown variant {other}"),
    }
}

struct Figures {
    median_us: f64,
    p99_us: f64,
    cpu_median_us: f64,
    wake_median_us: Option<f64>,
    payload_bytes: usize,
}

/// Sender side: starts the receiver, sends, collects the receiver's latencies.
fn sender(variant: &str, samples: usize) -> Figures {
    let instance = format!("bench-{}-{variant}", std::process::id());
    let rx = Receiver::start(
        variant,
        &instance,
        &[("PICO_BENCH_SAMPLES", samples.to_string())],
    );
    let total = WARMUP + samples;
    let mut cpu = Vec::with_capacity(total);
    // The part of `cpu` spent waking the receiver (notify / socket write).
    let mut wake = Vec::with_capacity(total);
    let mut payload_bytes = std::mem::size_of::<RawScan>();
    match variant {
        "raw" => {
            let (_node, svc, ev) = raw_services(&instance);
            let publisher = svc.publisher_builder().create().unwrap();
            let notifier = ev.notifier_builder().create().unwrap();
            std::thread::sleep(Duration::from_millis(100));
            for seq in 0..total as u64 {
                std::thread::sleep(PACE);
                let mut value = scan(seq);
                let c0 = thread_cpu();
                value.header.stamp_ns = mono();
                let sample = publisher.loan_uninit().unwrap();
                sample.write_payload(value).send().unwrap();
                let c1 = thread_cpu();
                notifier.notify().unwrap();
                let c2 = thread_cpu();
                cpu.push(c2 - c0);
                wake.push(c2 - c1);
            }
        }
        "harness" => {
            let mut node = Node::new(&NodeArgs::for_tests(&instance, "bench-tx"), 0).unwrap();
            let mut publisher = node.publisher(&topics::SCAN).unwrap();
            std::thread::sleep(Duration::from_millis(100));
            for seq in 0..total as u64 {
                std::thread::sleep(PACE);
                let mut value = scan(seq);
                let c0 = thread_cpu();
                value.header.stamp_ns = mono();
                publisher.publish(value).unwrap();
                cpu.push(thread_cpu() - c0);
            }
        }
        "json" => {
            let path = format!("/tmp/pico-bench-{instance}.sock");
            let mut stream = UnixStream::connect(&path).unwrap();
            let mut buf = Vec::new();
            for seq in 0..total as u64 {
                std::thread::sleep(PACE);
                let s = scan(seq);
                let c0 = thread_cpu();
                let js = JsonScan {
                    seq,
                    tick: seq,
                    stamp_ns: mono(),
                    angle_min_rad: s.angle_min_rad,
                    angle_increment_rad: s.angle_increment_rad,
                    ranges_m: s.ranges().to_vec(),
                };
                buf.clear();
                buf.extend_from_slice(&[0; 4]);
                serde_json::to_writer(&mut buf, &js).unwrap();
                let len = (buf.len() - 4) as u32;
                buf[..4].copy_from_slice(&len.to_le_bytes());
                let c1 = thread_cpu();
                stream.write_all(&buf).unwrap();
                let c2 = thread_cpu();
                cpu.push(c2 - c0);
                wake.push(c2 - c1);
                payload_bytes = buf.len() - 4;
            }
        }
        other => panic!("unknown variant {other}"),
    }
    let lat = rx.latencies(WARMUP, samples);
    let overhead = clock_overhead_ns();
    let mut cpu: Vec<u64> = cpu
        .into_iter()
        .skip(WARMUP)
        .map(|c| c.saturating_sub(overhead))
        .collect();
    cpu.sort_unstable();
    let mut wake: Vec<u64> = wake
        .into_iter()
        .skip(WARMUP)
        .map(|c| c.saturating_sub(overhead))
        .collect();
    wake.sort_unstable();
    Figures {
        median_us: percentile(&lat, 0.5),
        p99_us: percentile(&lat, 0.99),
        cpu_median_us: percentile(&cpu, 0.5),
        wake_median_us: (!wake.is_empty()).then(|| percentile(&wake, 0.5)),
        payload_bytes,
    }
}

fn main() {
    if let Ok(role) = std::env::var("PICO_BENCH_ROLE") {
        let instance = std::env::var("PICO_BENCH_INSTANCE").unwrap();
        let samples = std::env::var("PICO_BENCH_SAMPLES")
            .unwrap()
            .parse()
            .unwrap();
        receiver(&role, &instance, samples);
        return;
    }
    let args: Vec<String> = std::env::args().collect();
    let samples = args
        .iter()
        .position(|a| a == "--samples")
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse().ok())
        .unwrap_or(pico_harness::bench_size(5000, 500));
    let rounds = args
        .iter()
        .position(|a| a == "--rounds")
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse().ok())
        .unwrap_or(pico_harness::bench_size(3, 1));
    println!(
        "thread-CPU clock read costs {} ns (subtracted)",
        clock_overhead_ns()
    );
    println!(
        "one-way scan latency, {samples} samples per run after {WARMUP} warm-up, paced {PACE:?}; {rounds} interleaved rounds"
    );
    println!(
        "| round | variant | payload B | median µs | p99 µs | sender CPU µs/sample | of which the wake-up syscall |"
    );
    println!("|---|---|---|---|---|---|---|");
    let mut medians = std::collections::BTreeMap::<&str, Vec<f64>>::new();
    let mut cpus = std::collections::BTreeMap::<&str, Vec<f64>>::new();
    let mut wakes = std::collections::BTreeMap::<&str, Vec<f64>>::new();
    for round in 1..=rounds {
        for variant in ["raw", "harness", "json"] {
            let f = sender(variant, samples);
            let wake = f
                .wake_median_us
                .map_or("–".to_owned(), |w| format!("{w:.2}"));
            println!(
                "| {round} | {variant} | {} | {:.1} | {:.1} | {:.2} | {wake} |",
                f.payload_bytes, f.median_us, f.p99_us, f.cpu_median_us
            );
            if let Some(w) = f.wake_median_us {
                wakes.entry(variant).or_default().push(w);
            }
            medians.entry(variant).or_default().push(f.median_us);
            cpus.entry(variant).or_default().push(f.cpu_median_us);
        }
    }
    let mid = |v: &Vec<f64>| median(v);
    let (raw, harness, json) = (
        mid(&medians["raw"]),
        mid(&medians["harness"]),
        mid(&medians["json"]),
    );
    println!();
    println!(
        "median of round medians: raw {raw:.1} µs, harness {harness:.1} µs (+{:.1}%), json {json:.1} µs",
        (harness / raw - 1.0) * 100.0
    );
    let (h, j) = (mid(&cpus["harness"]), mid(&cpus["json"]));
    println!(
        "sender CPU per sample, all in: harness {h:.2} µs, json {j:.2} µs → json/harness = {:.1}×",
        j / h
    );
    let (rw, jw) = (mid(&wakes["raw"]), mid(&wakes["json"]));
    let (rh, jh) = (mid(&cpus["raw"]) - rw, j - jw);
    println!(
        "sender CPU without the wake-up: raw iceoryx2 hand-off {rh:.2} µs, json serialisation {jh:.2} µs → {:.1}×; wake-up: notify {rw:.2} µs, socket write {jw:.2} µs",
        jh / rh
    );
}
