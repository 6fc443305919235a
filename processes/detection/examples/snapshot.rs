//! Draws one scan and what detection finds in it, as an SVG.
//!
//! `cargo run -p pico-detection --example snapshot -- SCENARIO [SEED] [OUT.svg]`
//!
//! The scan is ray-cast by the simulator at the scenario's start pose for the
//! seed, with the scenario's noise; perception conditions it, detection finds
//! walls (dark lines), corners (blue concave, red convex) and doorway gaps
//! (dashed orange).
#![allow(clippy::print_stderr)]

use pico_detection::{DetectionConfig, Detector, svg};
use pico_ipc_types::{ConditionedScan, Features, Header, RawScan};
use pico_perception::{PerceptionConfig, condition_scan};
use pico_sim::Sim;
use pico_world::Scenario;
use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(scenario) = args.first() else {
        eprintln!("usage: snapshot SCENARIO [SEED] [OUT.svg]");
        return ExitCode::from(2);
    };
    let seed = args.get(1).and_then(|s| s.parse().ok());
    let out = PathBuf::from(
        args.get(2)
            .cloned()
            .unwrap_or_else(|| "detection.svg".into()),
    );
    let scenario = match Scenario::load(&PathBuf::from(scenario), seed) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    let mut sim = match Sim::new(scenario, None) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    let mut raw = Box::new(RawScan::new(Header::default()));
    sim.scan(&mut raw);
    let mut cond = Box::new(ConditionedScan::new(Header::default()));
    condition_scan(&raw, &PerceptionConfig::default(), &mut cond);
    let mut features = Box::new(Features::new(Header::default()));
    Detector::new(DetectionConfig::default()).detect(&cond, &mut features);
    if let Err(e) = std::fs::write(&out, svg::draw(&cond, &features)) {
        eprintln!("cannot write {}: {e}", out.display());
        return ExitCode::FAILURE;
    }
    eprintln!(
        "{}: {} walls, {} corners, {} gaps (PICO at {:?})",
        out.display(),
        features.segments().len(),
        features.corners().len(),
        features.gaps().len(),
        sim.pose()
    );
    ExitCode::SUCCESS
}
