//! Time per scan of the map localisers, on scans ray-cast in the 2019 final
//! with real-PICO noise: `corners` tracking (the sweep of ±0.3 rad, the
//! position, the wall check) and searching (the start-up sweep of ±π);
//! `particles` tracking (400 particles) and initialising (4000 over the start
//! area), each with the odometry step of the tick.
//!
//! `cargo bench -p pico-localiser --bench per_scan`
#![allow(clippy::unwrap_used, missing_docs)]
#![allow(clippy::disallowed_methods)] // a bench measures the wall clock on purpose

use pico_detection::{DetectionConfig, Detector};
use pico_ipc_types::{ConditionedScan, Features, Header, RawScan};
use pico_localiser::corners::{CornersConfig, CornersLocaliser, Seen};
use pico_localiser::particles::{ParticlesConfig, ParticlesLocaliser};
use pico_perception::{PerceptionConfig, condition_scan};
use pico_sim::Sim;
use pico_world::{Pose2, Scenario, Vec2};
use std::path::Path;
use std::time::Instant;

fn pct(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

type Scene = (Pose2, Vec<Vec2>, Vec<(Vec2, Vec2)>, Vec<Vec2>);

fn main() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../config/scenarios/hospital-2019-final.toml");
    let scenario = Scenario::load(&path, Some(1)).unwrap();
    let mut scenes: Vec<Scene> = Vec::new();
    let mut detector = Detector::new(DetectionConfig::default());
    for seed in 1..=pico_harness::bench_size(4, 1) {
        let mut sim = Sim::new(Scenario::load(&path, Some(seed)).unwrap(), None).unwrap();
        let mut raw = Box::new(RawScan::new(Header::default()));
        let mut cond = Box::new(ConditionedScan::new(Header::default()));
        let mut f = Box::new(Features::new(Header::default()));
        for k in 0..pico_harness::bench_size(300u64, 60) {
            sim.scan(&mut raw);
            condition_scan(&raw, &PerceptionConfig::default(), &mut cond);
            detector.detect(&cond, &mut f);
            let corners = f
                .corners()
                .iter()
                .map(|c| Vec2::new(c.x_m.into(), c.y_m.into()))
                .collect();
            let walls = f
                .segments()
                .iter()
                .map(|s| {
                    (
                        Vec2::new(s.x0_m.into(), s.y0_m.into()),
                        Vec2::new(s.x1_m.into(), s.y1_m.into()),
                    )
                })
                .collect();
            let points = cond
                .beams()
                .iter()
                .map(|b| Vec2::new(b.x_m.into(), b.y_m.into()))
                .collect();
            scenes.push((sim.pose(), corners, walls, points));
            let wz = if (k / 100) % 2 == 0 { 0.6 } else { -0.6 };
            let cmd = pico_sim::base::Twist {
                vx: 0.0,
                vy: 0.0,
                wz,
            };
            sim.advance(Some((sim.tick(), cmd)));
        }
    }
    let guess = CornersLocaliser::start_guess(&scenario.map);
    let (mut tracking, mut searching) = (Vec::new(), Vec::new());
    let (mut p_tracking, mut p_init) = (Vec::new(), Vec::new());
    let mut tracker = ParticlesLocaliser::new(ParticlesConfig::default(), &scenario.map, 1);
    for _round in 0..pico_harness::bench_size(3, 1) {
        for (truth, _, _, points) in &scenes {
            tracker.reset(truth.p, Some(truth.yaw));
            let t0 = Instant::now();
            tracker.odometry(Pose2::new(0.0, 0.0, 0.0));
            tracker.odometry(Pose2::new(0.01, 0.0, 0.02));
            tracker.scan(points);
            p_tracking.push(t0.elapsed().as_secs_f64() * 1e6);
        }
        for (_, _, _, points) in scenes.iter().step_by(10) {
            let mut init = ParticlesLocaliser::new(ParticlesConfig::default(), &scenario.map, 1);
            let t0 = Instant::now();
            init.odometry(Pose2::new(0.0, 0.0, 0.0));
            init.odometry(Pose2::new(0.0, 0.0, 0.02));
            init.scan(points);
            p_init.push(t0.elapsed().as_secs_f64() * 1e6);
        }
        for (truth, corners, walls, beams) in &scenes {
            let seen = Seen {
                corners,
                walls,
                beams,
            };
            let mut loc = CornersLocaliser::new(CornersConfig::default(), &scenario.map, guess);
            let t0 = Instant::now();
            std::hint::black_box(loc.update(seen));
            searching.push(t0.elapsed().as_secs_f64() * 1e6);
            loc.reset(truth.p + Vec2::new(0.03, -0.02), Some(truth.yaw + 0.02));
            let t0 = Instant::now();
            std::hint::black_box(loc.update(seen));
            tracking.push(t0.elapsed().as_secs_f64() * 1e6);
        }
    }
    println!(
        "{} scans (hospital-2019-final, 4 seeds, rotating in place in the start area), 3 passes",
        scenes.len()
    );
    println!("| corners localiser | median µs | p99 µs |");
    println!("|---|---|---|");
    println!(
        "| tracking (±0.3 rad sweep, position, wall check) | {:.1} | {:.1} |",
        pct(&mut tracking.clone(), 0.5),
        pct(&mut tracking, 0.99)
    );
    println!(
        "| searching (±π sweep, two refinements, wall check) | {:.1} | {:.1} |",
        pct(&mut searching.clone(), 0.5),
        pct(&mut searching, 0.99)
    );
    println!("| particles localiser | median µs | p99 µs |");
    println!("|---|---|---|");
    println!(
        "| tracking (400 particles, 50 beams, motion + weights + resampling) | {:.1} | {:.1} |",
        pct(&mut p_tracking.clone(), 0.5),
        pct(&mut p_tracking, 0.99)
    );
    println!(
        "| initialising (4000 particles over the start area) | {:.1} | {:.1} |",
        pct(&mut p_init.clone(), 0.5),
        pct(&mut p_init, 0.99)
    );
}
