//! The same scenario and seed give the same run, bit for bit (issue 3).
#![allow(clippy::unwrap_used)] // a failed unwrap here is a failed test

use pico_ipc_types::RawScan;
use pico_sim::Sim;
use pico_sim::base::Twist;
use pico_world::Scenario;
use std::path::Path;

fn scenario(name: &str, seed: u64) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../config/scenarios")
        .join(name);
    Scenario::load(&path, Some(seed)).unwrap()
}

/// Runs 600 ticks with a scripted command that depends on the scan (so that
/// any difference in the sensor stream changes the trajectory too).
fn run(name: &str, seed: u64) -> (Vec<[u64; 3]>, String) {
    let mut sim = Sim::new(scenario(name, seed), None).unwrap();
    let mut scan = Box::new(RawScan::new(Default::default()));
    let mut trajectory = Vec::new();
    for _ in 0..600 {
        sim.scan(&mut scan);
        let ahead = scan.ranges_m[500];
        let cmd = if ahead > 0.6 {
            Twist {
                vx: 0.4,
                vy: 0.05,
                wz: 0.1,
            }
        } else {
            Twist {
                vx: 0.0,
                vy: 0.0,
                wz: 0.8,
            }
        };
        sim.advance(Some((sim.tick(), cmd)));
        let p = sim.pose();
        trajectory.push([p.p.x.to_bits(), p.p.y.to_bits(), p.yaw.to_bits()]);
    }
    let report = sim.report(0.0).without_wall_clock();
    (trajectory, serde_json::to_string(&report).unwrap())
}

#[test]
fn the_same_seed_gives_an_identical_trajectory_and_report() {
    for name in ["hospital-2019-final.toml", "escape-random.toml"] {
        let (t1, r1) = run(name, 7);
        let (t2, r2) = run(name, 7);
        assert_eq!(t1, t2, "{name}: trajectories differ");
        assert_eq!(r1, r2, "{name}: reports differ");
        let (t3, _) = run(name, 8);
        assert_ne!(t1, t3, "{name}: another seed gives another run");
    }
}

#[test]
fn the_seed_draws_the_start_pose_and_yaw_inside_the_start_area() {
    let mut yaws = Vec::new();
    for seed in 0..20 {
        let sim = Sim::new(scenario("hospital-2019-final.toml", seed), None).unwrap();
        let p = sim.pose();
        assert!(sim.scenario().map.in_start_area(p.p), "seed {seed}: {p:?}");
        yaws.push(p.yaw);
    }
    yaws.sort_by(f64::total_cmp);
    assert!(
        yaws[19] - yaws[0] > 4.0,
        "headings spread over the circle: {yaws:?}"
    );
}

#[test]
fn people_stop_rather_than_walk_through_the_robot() {
    // A person walking straight at a robot that stands in the hallway.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../maps/hospital-2019.json");
    let toml = format!(
        "name = \"p\"\nchallenge = \"hospital\"\nmap = \"{}\"\ncabinets = [0]\n[start]\nx = 3.5\ny = 3.0\nyaw = 0.0\n[[people]]\nradius = 0.2\nspeed = 0.5\npath = [[3.5, 0.8], [3.5, 5.5]]\n[noise]\nprofile = \"clean\"\n",
        path.display()
    );
    let sc = Scenario::parse(Path::new("p.toml"), &toml, Some(1)).unwrap();
    let mut sim = Sim::new(sc, None).unwrap();
    for _ in 0..900 {
        sim.advance(Some((sim.tick(), Twist::default())));
    }
    assert_eq!(
        sim.referee().bumps.len(),
        0,
        "the person never touched the standing robot"
    );
}
