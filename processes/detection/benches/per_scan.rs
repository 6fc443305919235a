//! Time per 1000-beam scan of perception (conditioning) and detection (wall
//! finding), on scans ray-cast in the 2019 hospital with real-PICO noise.
//!
//! `cargo bench -p pico-detection --bench per_scan`
#![allow(clippy::unwrap_used, missing_docs)]
#![allow(clippy::disallowed_methods)] // a bench measures the wall clock on purpose

use pico_detection::{DetectionConfig, Detector};
use pico_ipc_types::{ConditionedScan, Features, Header, RawScan};
use pico_perception::{PerceptionConfig, condition_scan};
use pico_sim::Sim;
use pico_world::Scenario;
use std::path::Path;
use std::time::Instant;

fn pct(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

fn main() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../config/scenarios/hospital-2019-final.toml");
    let mut scans = Vec::new();
    for seed in 1..=pico_harness::bench_size(4, 1) {
        let mut sim = Sim::new(Scenario::load(&path, Some(seed)).unwrap(), None).unwrap();
        for k in 0..pico_harness::bench_size(500u64, 100) {
            let mut raw = Box::new(RawScan::new(Header::default()));
            sim.scan(&mut raw);
            scans.push(raw);
            let wz = if (k / 100) % 2 == 0 { 0.6 } else { -0.6 };
            sim.advance(Some((
                sim.tick(),
                pico_sim::base::Twist {
                    vx: 0.0,
                    vy: 0.0,
                    wz,
                },
            )));
        }
    }
    let pcfg = PerceptionConfig::default();
    let mut detector = Detector::new(DetectionConfig::default());
    let mut cond = Box::new(ConditionedScan::new(Header::default()));
    let mut feats = Box::new(Features::new(Header::default()));
    let (mut tp, mut td) = (Vec::new(), Vec::new());
    for _round in 0..pico_harness::bench_size(3, 1) {
        for raw in &scans {
            let t0 = Instant::now();
            condition_scan(raw, &pcfg, &mut cond);
            let t1 = Instant::now();
            detector.detect(&cond, &mut feats);
            let t2 = Instant::now();
            std::hint::black_box(&feats);
            tp.push((t1 - t0).as_secs_f64() * 1e6);
            td.push((t2 - t1).as_secs_f64() * 1e6);
        }
    }
    println!(
        "{} scans (hospital-2019-final, 4 seeds, rotating in place), 3 passes",
        scans.len()
    );
    println!("| stage | median µs | p99 µs |");
    println!("|---|---|---|");
    println!(
        "| perception (filter + polar→cartesian) | {:.1} | {:.1} |",
        pct(&mut tp.clone(), 0.5),
        pct(&mut tp, 0.99)
    );
    println!(
        "| detection (split, RANSAC, merge, corners, gaps) | {:.1} | {:.1} |",
        pct(&mut td.clone(), 0.5),
        pct(&mut td, 0.99)
    );
}
