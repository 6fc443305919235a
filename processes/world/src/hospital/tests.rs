use super::*;
use crate::geometry::point_in_polygon;
use std::path::Path;

fn hospital() -> (Map, PointMap) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../maps");
    let map = Map::load(&dir.join("hospital-2019.json")).unwrap();
    let pm = PointMap::load(&dir.join("hospital-2019.points.json"), Some(&map)).unwrap();
    (map, pm)
}

fn polygon(o: &DrawnObstacle) -> Vec<Vec2> {
    o.polygon.iter().map(|&[x, y]| Vec2::new(x, y)).collect()
}

#[test]
fn drawn_hospitals_keep_to_the_ranges_and_clear_of_walls_doors_start_and_points() {
    let (map, pm) = hospital();
    let spec = HospitalSpec::default();
    spec.validate(&map).unwrap();
    for seed in 0..60 {
        let d = generate(&spec, &map, &pm, &map.start_area, seed).unwrap();
        assert!((2..=4).contains(&d.cabinets.len()), "seed {seed}");
        let mut c = d.cabinets.clone();
        c.sort_unstable();
        c.dedup();
        assert_eq!(c.len(), d.cabinets.len(), "seed {seed}: a cabinet twice");
        assert!(
            d.closed_doors.len() <= 2 && d.people.len() <= 2,
            "seed {seed}"
        );
        for p in &d.people {
            let [a, b] = p.path.map(|[x, y]| Vec2::new(x, y));
            for c in &map.cabinets {
                let f = c.front();
                let out = Segment::new(f.a + c.outward() * 0.5, f.b + c.outward() * 0.5);
                assert!(
                    out.distance_to(&Segment::new(a, b)) >= 0.5,
                    "seed {seed}: a person before a cabinet"
                );
            }
        }
        assert!((1..=4).contains(&d.obstacles.len()), "seed {seed}");
        for o in &d.obstacles {
            let poly = polygon(o);
            assert!(
                o.size.iter().all(|s| (0.2..=0.8).contains(s)),
                "seed {seed}: {o:?}"
            );
            for w in map
                .walls
                .iter()
                .chain(map.cabinets.iter().flat_map(|c| &c.sides))
            {
                assert!(polygon_distance(&poly, w) > 0.0, "seed {seed}: in a wall");
            }
            for door in &map.doors {
                assert!(polygon_distance(&poly, door) >= DOOR_CLEARANCE_M);
            }
            for &p in &pm.points {
                assert!(!point_in_polygon(p, &poly), "seed {seed}: on a point");
            }
            for c in &map.cabinets {
                // The middle of the approach, 0.5 m out from the front.
                let f = c.front();
                let out = Segment::new(f.a + c.outward() * 0.5, f.b + c.outward() * 0.5);
                assert!(
                    polygon_distance(&poly, &out) >= 0.3,
                    "seed {seed}: in an approach"
                );
            }
            assert!(map.encloses(Vec2::new(o.centre[0], o.centre[1])));
        }
    }
}

#[test]
fn every_cabinet_drawn_is_reachable_and_obstacles_stand_on_paths_too() {
    let (map, pm) = hospital();
    let spec = HospitalSpec::default();
    let (mut on_path, mut closing) = (0, 0);
    for seed in 0..60 {
        let d = generate(&spec, &map, &pm, &map.start_area, seed).unwrap();
        // An independent check at the passage's full width, on a fresh grid.
        let (lo, hi) = map.bounds();
        let mut g = Grid::new(lo, hi, &fixed_solids(&map));
        for &i in &d.closed_doors {
            g.add_segment(&map.doors[i], 1.0);
        }
        for o in &d.obstacles {
            g.add_polygon(&polygon(o), 1.0);
        }
        let seen = g.reach(g.cells_in(&map.start_area), passage_radius(), |_| true);
        for &c in &d.cabinets {
            let p = pm.points[pm.cabinet_point(c).unwrap()];
            assert!(
                g.cells_around(p, 0.45).iter().any(|&i| seen[i]),
                "seed {seed}: cabinet {c} cut off"
            );
        }
        for o in &d.obstacles {
            let poly = polygon(o);
            let on = pm.paths().iter().any(|&(a, b)| {
                polygon_distance(&poly, &Segment::new(pm.points[a], pm.points[b]))
                    < FOOTPRINT_HALF_WIDTH_M
            });
            on_path += usize::from(on);
            closing += usize::from(!o.closes.is_empty());
        }
    }
    assert!(on_path >= 10, "only {on_path} obstacles on a path");
    assert!(closing >= 1, "no obstacle closed a way in 60 seeds");
}

const FOOTPRINT_HALF_WIDTH_M: f64 = crate::FOOTPRINT_WIDTH_M / 2.0;

#[test]
fn a_seed_always_draws_the_same_hospital() {
    let (map, pm) = hospital();
    let spec = HospitalSpec::default();
    let a = generate(&spec, &map, &pm, &map.start_area, 5).unwrap();
    assert_eq!(a, generate(&spec, &map, &pm, &map.start_area, 5).unwrap());
    assert_ne!(a, generate(&spec, &map, &pm, &map.start_area, 6).unwrap());
}

#[test]
fn ranges_that_do_not_fit_the_map_are_refused() {
    let (map, _) = hospital();
    let spec = HospitalSpec {
        cabinets: [2, 9],
        ..HospitalSpec::default()
    };
    let e = spec.validate(&map).unwrap_err();
    assert!(
        e.contains("`cabinets` = [2, 9]") && e.contains("[1, 4]"),
        "{e}"
    );
    let spec = HospitalSpec {
        obstacle_size: [0.8, 0.2],
        ..HospitalSpec::default()
    };
    assert!(spec.validate(&map).unwrap_err().contains("obstacle_size"));
}

#[test]
fn people_walk_along_paths_across_open_doorways_and_beside_obstacles_on_paths() {
    let (map, pm) = hospital();
    let spec = HospitalSpec::default();
    let paths: Vec<Segment> = pm
        .paths()
        .iter()
        .map(|&(a, b)| Segment::new(pm.points[a], pm.points[b]))
        .collect();
    let mut seen = [0; 3];
    for seed in 0..120 {
        let d = generate(&spec, &map, &pm, &map.start_area, seed).unwrap();
        for p in &d.people {
            let s = p.segment();
            match p.walk {
                Walk::Along => {
                    seen[0] += 1;
                    assert!(
                        paths
                            .iter()
                            .any(|q| q.distance(s.a) < 1e-9 && q.distance(s.b) < 1e-9),
                        "seed {seed}: along no path: {p:?}"
                    );
                }
                Walk::Across => {
                    seen[1] += 1;
                    let door = map
                        .doors
                        .iter()
                        .position(|door| door.intersects(&s))
                        .unwrap_or_else(|| panic!("seed {seed}: through no doorway: {p:?}"));
                    assert!(
                        !d.closed_doors.contains(&door),
                        "seed {seed}: a closed door"
                    );
                }
                Walk::Beside => {
                    seen[2] += 1;
                    // An obstacle stands on a path, and the person walks
                    // past it through the passage beside it.
                    let by = d
                        .obstacles
                        .iter()
                        .map(polygon)
                        .find(|poly| {
                            let gap = polygon_distance(poly, &s);
                            (0.05..=p.radius_m + 0.15).contains(&gap)
                        })
                        .unwrap_or_else(|| panic!("seed {seed}: beside no obstacle: {p:?}"));
                    assert!(
                        paths.iter().any(|q| polygon_distance(&by, q) < 1e-9),
                        "seed {seed}: the obstacle stands off every path"
                    );
                    for w in fixed_solids(&map) {
                        assert!(w.distance_to(&s) >= 0.3, "seed {seed}: no passage");
                    }
                }
            }
        }
    }
    assert!(seen.iter().all(|&n| n >= 10), "walks drawn: {seen:?}");
}
