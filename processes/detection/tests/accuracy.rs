//! Detection accuracy against ground truth (issue 5): scans ray-cast by the
//! simulator's LRF from many poses in the 2019 hospital and in generated
//! escape rooms, with the real PICO's noise and dust; the map's visible wall
//! stretches, corners and doorways are the truth. Prints the measured figures.
#![allow(clippy::unwrap_used, clippy::print_stderr)] // a failed unwrap here is a failed test

use pico_detection::{DetectionConfig, Detector};
use pico_ipc_types::{ConditionedScan, Features, Header, RawScan};
use pico_perception::{PerceptionConfig, condition_scan};
use pico_sim::lidar::{BEAMS, Lidar};
use pico_world::escape::{RoomSpec, generate};
use pico_world::geometry::Segment;
use pico_world::{Map, Pose2, Vec2, footprint};
use rand::{Rng, SeedableRng};
use std::path::Path;

struct Truth {
    seg: usize,
    a: Vec2,
    b: Vec2,
}

#[derive(Default)]
struct Tally {
    stretches: usize,
    found: usize,
    endpoint_errors: Vec<f64>,
    detected: usize,
    spurious: usize,
    corners: usize,
    corners_found: usize,
    corner_errors: Vec<f64>,
    doors_seen: usize,
    doors_found: usize,
}

fn noisy(
    lidar: &mut Lidar,
    pose: Pose2,
    solids: &[Segment],
    rng: &mut impl Rng,
) -> (RawScan, Box<[f64; BEAMS]>) {
    let mut exact = Box::new([0.0; BEAMS]);
    lidar.cast(pose, solids, &[], &mut exact);
    let mut raw = RawScan::new(Header::at(rng.gen_range(0..1_000_000), 0));
    raw.count = BEAMS as u32;
    for (r, &e) in raw.ranges_m.iter_mut().zip(exact.iter()) {
        *r = if rng.gen_bool(0.003) {
            rng.gen_range(0.01..0.1)
        } else if !e.is_finite() || e > 12.0 {
            rng.gen_range(0.0..0.004)
        } else {
            (e + rng.gen_range(-0.01..=0.01)) as f32
        };
    }
    (raw, exact)
}

fn hit_segment(p: Vec2, solids: &[Segment]) -> Option<usize> {
    solids.iter().position(|s| s.distance(p) < 1e-6)
}

/// Judges the features of one scan from `pose` against the truth.
fn judge(
    pose: Pose2,
    exact: &[f64; BEAMS],
    solids: &[Segment],
    f: &Features,
    t: &mut Tally,
    doors: Option<(Vec2, Vec2)>,
) {
    let hit = |i: usize| {
        let r = exact[i];
        r.is_finite().then(|| {
            pose.to_world(Vec2::new(
                r * Lidar::angle(i).cos(),
                r * Lidar::angle(i).sin(),
            ))
        })
    };
    let ids: Vec<Option<usize>> = (0..BEAMS)
        .map(|i| hit(i).and_then(|p| hit_segment(p, solids)))
        .collect();
    // Visible stretches: runs of beams on one segment, within the trusted 10 m.
    let mut stretches = Vec::new();
    let mut i = 0;
    while i < BEAMS {
        let Some(id) = ids[i] else {
            i += 1;
            continue;
        };
        let mut j = i;
        while j + 1 < BEAMS && ids[j + 1] == Some(id) && exact[j + 1] <= 10.0 {
            j += 1;
        }
        if exact[i] <= 10.0 {
            let (a, b) = (hit(i).unwrap(), hit(j).unwrap());
            stretches.push((Truth { seg: id, a, b }, i, j));
        }
        i = j + 1;
    }
    let detected: Vec<(Vec2, Vec2)> = f
        .segments()
        .iter()
        .map(|s| {
            (
                pose.to_world(Vec2::new(s.x0_m as f64, s.y0_m as f64)),
                pose.to_world(Vec2::new(s.x1_m as f64, s.y1_m as f64)),
            )
        })
        .collect();
    let on = |tr: &Truth, d: &(Vec2, Vec2)| {
        let line = solids[tr.seg];
        let dir = (tr.b - tr.a) * (1.0 / tr.a.metric_distance(&tr.b).max(1e-9));
        let near = |p: Vec2| {
            let e = line.b - line.a;
            let n = Vec2::new(-e.y, e.x) * (1.0 / e.norm());
            (p - line.a).dot(&n).abs() < 0.05
        };
        if !(near(d.0) && near(d.1)) {
            return 0.0;
        }
        let (s0, s1) = ((d.0 - tr.a).dot(&dir), (d.1 - tr.a).dot(&dir));
        let (lo, hi) = (s0.min(s1), s0.max(s1));
        (hi.min(tr.a.metric_distance(&tr.b)) - lo.max(0.0)).max(0.0)
    };
    for (tr, _, _) in &stretches {
        let len = tr.a.metric_distance(&tr.b);
        if len < 0.3 {
            continue;
        }
        t.stretches += 1;
        let matched: Vec<&(Vec2, Vec2)> = detected.iter().filter(|d| on(tr, d) > 0.0).collect();
        let covered: f64 = matched.iter().map(|d| on(tr, d)).sum();
        if covered >= 0.5 * len {
            t.found += 1;
            for end in [tr.a, tr.b] {
                let e = matched
                    .iter()
                    .flat_map(|d| [d.0, d.1])
                    .map(|p| p.metric_distance(&end))
                    .fold(f64::INFINITY, f64::min);
                t.endpoint_errors.push(e);
            }
        }
    }
    for d in &detected {
        if d.0.metric_distance(&d.1) < 0.3 {
            continue;
        }
        t.detected += 1;
        if !stretches.iter().any(|(tr, _, _)| on(tr, d) > 0.0) {
            t.spurious += 1;
        }
    }
    // Corners: consecutive stretches on two segments that share an end point.
    for w in stretches.windows(2) {
        let ((ta, _, ja), (tb, ib, _)) = (&w[0], &w[1]);
        if *ib != ja + 1 || ta.a.metric_distance(&ta.b) < 0.2 || tb.a.metric_distance(&tb.b) < 0.2 {
            continue;
        }
        let (sa, sb) = (solids[ta.seg], solids[tb.seg]);
        let shared = [sa.a, sa.b]
            .into_iter()
            .find(|p| p.metric_distance(&sb.a) < 1e-9 || p.metric_distance(&sb.b) < 1e-9);
        let Some(c) = shared else { continue };
        if c.metric_distance(&ta.b) > 0.05 {
            continue;
        }
        t.corners += 1;
        let e = f
            .corners()
            .iter()
            .map(|k| {
                pose.to_world(Vec2::new(k.x_m as f64, k.y_m as f64))
                    .metric_distance(&c)
            })
            .fold(f64::INFINITY, f64::min);
        if e < 0.03 {
            t.corners_found += 1;
        }
        t.corner_errors.push(e);
    }
    if let Some((e1, e2)) = doors {
        let visible = |e: Vec2| {
            let l = pose.to_local(e);
            let a = l.y.atan2(l.x);
            if a.abs() > 1.95 {
                return false;
            }
            let i = ((a + 2.0) / (4.0 / 999.0)).round() as usize;
            (i.saturating_sub(1)..=(i + 1).min(BEAMS - 1))
                .any(|k| (exact[k] - l.norm()).abs() < 0.03)
                && l.norm() < 9.5
        };
        if visible(e1) && visible(e2) {
            t.doors_seen += 1;
            let found = f.gaps().iter().any(|g| {
                let (a, b) = (
                    pose.to_world(Vec2::new(g.x0_m as f64, g.y0_m as f64)),
                    pose.to_world(Vec2::new(g.x1_m as f64, g.y1_m as f64)),
                );
                (a.metric_distance(&e1) < 0.1 && b.metric_distance(&e2) < 0.1)
                    || (a.metric_distance(&e2) < 0.1 && b.metric_distance(&e1) < 0.1)
            });
            if found {
                t.doors_found += 1;
            }
        }
    }
}

fn free_pose(map: &Map, solids: &[Segment], lo: Vec2, hi: Vec2, rng: &mut impl Rng) -> Pose2 {
    loop {
        let p = Vec2::new(rng.gen_range(lo.x..hi.x), rng.gen_range(lo.y..hi.y));
        let pose = Pose2 {
            p,
            yaw: rng.gen_range(-std::f64::consts::PI..std::f64::consts::PI),
        };
        let mut fp = footprint(pose);
        fp.half_x += 0.1;
        fp.half_y += 0.1;
        if map.encloses(p)
            && !solids.iter().any(|s| fp.touches_segment(s))
            && !map
                .cabinets
                .iter()
                .any(|c| pico_world::geometry::point_in_polygon(p, &c.sides.map(|s| s.a)))
        {
            return pose;
        }
    }
}

fn pct(v: &[f64], p: f64) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v.get(((v.len().max(1) - 1) as f64 * p).round() as usize)
        .copied()
        .unwrap_or(0.0)
}

#[test]
fn detection_meets_its_accuracy_targets_in_the_hospital_and_escape_rooms() {
    let mut lidar = Lidar::new();
    let mut detector = Detector::new(DetectionConfig::default());
    let pcfg = PerceptionConfig::default();
    let mut cond = Box::new(ConditionedScan::new(Header::default()));
    let mut features = Box::new(Features::new(Header::default()));
    let mut rng = rand_pcg::Pcg64::seed_from_u64(2019);
    let mut t = Tally::default();

    let map =
        Map::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../maps/hospital-2019.json"))
            .unwrap();
    let mut solids = map.walls.clone();
    for c in &map.cabinets {
        solids.extend_from_slice(&c.sides);
    }
    let (lo, hi) = map.bounds();
    for _ in 0..300 {
        let pose = free_pose(&map, &solids, lo, hi, &mut rng);
        let (raw, exact) = noisy(&mut lidar, pose, &solids, &mut rng);
        condition_scan(&raw, &pcfg, &mut cond);
        detector.detect(&cond, &mut features);
        judge(pose, &exact, &solids, &features, &mut t, None);
    }
    let hospital = (t.found, t.stretches);

    for seed in 0..40 {
        let room = generate(&RoomSpec::default(), seed);
        let solids = room.map.walls.clone();
        let doors = (room.map.points[5], room.map.points[0]);
        let (lo, hi) = (room.start_area[0], room.start_area[2]);
        for _ in 0..10 {
            let pose = free_pose(&room.map, &solids, lo, hi, &mut rng);
            let (raw, exact) = noisy(&mut lidar, pose, &solids, &mut rng);
            condition_scan(&raw, &pcfg, &mut cond);
            detector.detect(&cond, &mut features);
            judge(pose, &exact, &solids, &features, &mut t, Some(doors));
        }
    }

    let found = t.found as f64 / t.stretches as f64;
    let within5 = t.endpoint_errors.iter().filter(|&&e| e <= 0.05).count() as f64
        / t.endpoint_errors.len() as f64;
    let spurious = t.spurious as f64 / t.detected.max(1) as f64;
    let corners = t.corners_found as f64 / t.corners.max(1) as f64;
    let doors = t.doors_found as f64 / t.doors_seen.max(1) as f64;
    eprintln!(
        "detection accuracy (300 hospital poses, 400 escape-room poses, real-pico noise and dust):"
    );
    eprintln!(
        "  wall stretches > 0.3 m found: {}/{} = {:.1} % (hospital {}/{})",
        t.found,
        t.stretches,
        100.0 * found,
        hospital.0,
        hospital.1
    );
    eprintln!(
        "  end points within 5 cm: {:.1} % (median {:.1} cm, p95 {:.1} cm)",
        100.0 * within5,
        100.0 * pct(&t.endpoint_errors, 0.5),
        100.0 * pct(&t.endpoint_errors, 0.95)
    );
    eprintln!(
        "  corners within 3 cm: {}/{} = {:.1} % (median {:.1} cm)",
        t.corners_found,
        t.corners,
        100.0 * corners,
        100.0 * pct(&t.corner_errors, 0.5)
    );
    eprintln!(
        "  spurious segments: {}/{} = {:.2} %",
        t.spurious,
        t.detected,
        100.0 * spurious
    );
    eprintln!(
        "  doorways found when seen: {}/{} = {:.1} %",
        t.doors_found,
        t.doors_seen,
        100.0 * doors
    );
    assert!(found >= 0.95, "found {found}");
    assert!(within5 >= 0.95, "end points within 5 cm: {within5}");
    assert!(corners >= 0.95, "corners within 3 cm: {corners}");
    assert!(spurious <= 0.02, "spurious {spurious}");
    assert!(
        t.doors_seen > 50 && doors >= 0.95,
        "doors {doors} of {}",
        t.doors_seen
    );
}
