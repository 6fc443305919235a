//! Simulator speed: ticks per second of the whole tick (ray-cast scan with
//! noise, kinematics, collision check, people, referee) on one core.
//!
//! `taskset -c 0 cargo bench -p pico-sim --bench sim_tick`
#![allow(clippy::unwrap_used, missing_docs)]
#![allow(clippy::disallowed_methods)] // a bench measures the wall clock on purpose

use pico_ipc_types::RawScan;
use pico_sim::Sim;
use pico_sim::base::Twist;
use pico_world::Scenario;
use std::path::Path;
use std::time::Instant;

fn main() {
    let ticks = pico_harness::bench_size(20_000u64, 2_000);
    let rounds = pico_harness::bench_size(5, 1);
    println!("| scenario | round | ticks/s (whole tick) | µs per tick |");
    println!("|---|---|---|---|");
    for name in ["hospital-2019-final.toml", "escape-random.toml"] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../config/scenarios")
            .join(name);
        let mut rates = Vec::new();
        for round in 1..=rounds {
            let scenario = Scenario::load(&path, Some(round)).unwrap();
            let mut sim = Sim::new(scenario, None).unwrap();
            let mut scan = Box::new(RawScan::new(Default::default()));
            let t0 = Instant::now();
            for _ in 0..ticks {
                sim.scan(&mut scan);
                // Wander: drive ahead, turn when something is close.
                let ahead = scan.ranges_m[480..520]
                    .iter()
                    .copied()
                    .fold(f32::INFINITY, f32::min);
                let cmd = if ahead > 0.7 {
                    Twist {
                        vx: 0.4,
                        vy: 0.0,
                        wz: 0.05,
                    }
                } else {
                    Twist {
                        vx: 0.0,
                        vy: 0.0,
                        wz: 1.0,
                    }
                };
                sim.advance(Some((sim.tick(), cmd)));
                std::hint::black_box(&scan);
            }
            let dt = t0.elapsed().as_secs_f64();
            let rate = ticks as f64 / dt;
            rates.push(rate);
            println!("| {name} | {round} | {rate:.0} | {:.1} |", 1e6 / rate);
        }
        rates.sort_by(f64::total_cmp);
        println!(
            "| {name} | median | {:.0} | {:.1} |",
            rates[rounds as usize / 2],
            1e6 / rates[rounds as usize / 2]
        );
    }
}
