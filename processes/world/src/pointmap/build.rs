//! Point maps built from a map, so that a new hospital needs no hand-placed
//! points: a point in front of every cabinet, one each side of every
//! doorway, points through the rooms and hallways where PICO has room (the
//! roomiest places first, a metre apart), and a straight path between two
//! points wherever PICO's footprint clears the walls by a margin all the way,
//! weighted by its length.

use super::PointMap;
use crate::geometry::{Segment, Vec2};
use crate::grid::Grid;
use crate::{CABINET_REGION_DEPTH_M, Map};

/// A path keeps PICO's centre this far from every wall and cabinet: its
/// footprint's half diagonal (0.27 m) and 5 cm.
pub const PATH_CLEARANCE_M: f64 = 0.32;
/// Near a cabinet's point (the last [`CABINET_END_M`] of a path to it) the
/// path may come this close: the point itself lies 0.2 m from the front.
const CABINET_CLEARANCE_M: f64 = 0.17;
/// How far from its cabinet's point a path counts as arriving.
const CABINET_END_M: f64 = 0.45;
/// A room point needs this much room around it.
const POINT_CLEARANCE_M: f64 = 0.4;
/// Room points lie at least this far from every other point.
const SPACING_M: f64 = 1.0;
/// A doorway's points lie this far out from the door, either side.
const DOOR_OUT_M: f64 = 0.45;
/// The longest path considered.
const MAX_PATH_M: f64 = 3.0;
/// A path is left out when two others through a third point are at most
/// this much longer together.
const DETOUR_RATIO: f64 = 1.1;

/// Builds the point map of `map`; an error names the cabinet PICO could not
/// reach from the start area, a start area with no room for PICO, or a map
/// whose rooms need more than [`super::MAX_POINTS`] points.
pub fn build(map: &Map) -> Result<PointMap, String> {
    let (lo, hi) = map.bounds();
    let solids: Vec<Segment> = map
        .walls
        .iter()
        .copied()
        .chain(map.cabinets.iter().flat_map(|c| c.sides))
        .collect();
    let grid = Grid::new(lo, hi, &solids);
    if map.start_area.is_empty() {
        return Err("the map has no start area to build the point map from".into());
    }
    let start: Vec<usize> = grid
        .cells_in(&map.start_area)
        .into_iter()
        .filter(|&i| grid.clearance(i) >= PATH_CLEARANCE_M)
        .collect();
    if start.is_empty() {
        return Err(format!(
            "the start area has no place where PICO clears the walls by {PATH_CLEARANCE_M} m"
        ));
    }
    let reach = grid.reach(start, PATH_CLEARANCE_M, |_| true);
    let reachable = |p: Vec2| grid.cell(p).is_some_and(|i| reach[i]);

    let mut points: Vec<Vec2> = Vec::new();
    let mut cabinet: Vec<Option<u32>> = Vec::new();
    for (c, cab) in map.cabinets.iter().enumerate() {
        points.push(cab.front_point(CABINET_REGION_DEPTH_M));
        cabinet.push(Some(c as u32));
    }
    for d in &map.doors {
        let mid = (d.a + d.b) * 0.5;
        let along = (d.b - d.a) / d.length().max(1e-9);
        let normal = Vec2::new(-along.y, along.x);
        for side in [1.0, -1.0] {
            let p = mid + normal * (side * DOOR_OUT_M);
            if reachable(p) {
                points.push(p);
                cabinet.push(None);
            }
        }
    }
    // The roomiest reachable places first, each a metre from all before it.
    let mut room: Vec<(f64, Vec2)> = grid
        .centres()
        .filter(|&(i, _)| reach[i] && grid.clearance(i) >= POINT_CLEARANCE_M)
        .map(|(i, p)| (grid.clearance(i), p))
        .collect();
    room.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.x.total_cmp(&b.1.x)));
    for (_, p) in room {
        if points.iter().all(|q| q.metric_distance(&p) >= SPACING_M) {
            if points.len() == super::MAX_POINTS {
                return Err(format!(
                    "the map's rooms need more than {} points a metre apart, the most a point map has: too large a map",
                    super::MAX_POINTS
                ));
            }
            points.push(p);
            cabinet.push(None);
        }
    }

    // Millimetres are precision enough, and read back as written.
    let points: Vec<Vec2> = points
        .iter()
        .map(|p| {
            Vec2::new(
                (p.x * 1000.0).round() / 1000.0,
                (p.y * 1000.0).round() / 1000.0,
            )
        })
        .collect();
    let n = points.len();
    let clear = |a: usize, b: usize| {
        let (pa, pb) = (points[a], points[b]);
        let len = pa.metric_distance(&pb);
        if !(1e-6..=MAX_PATH_M).contains(&len) {
            return false;
        }
        let steps = (len / 0.025).ceil() as usize;
        (0..=steps).all(|k| {
            let p = pa + (pb - pa) * (k as f64 / steps as f64);
            let near_cabinet = [a, b]
                .iter()
                .any(|&e| cabinet[e].is_some() && p.metric_distance(&points[e]) <= CABINET_END_M);
            let need = if near_cabinet {
                CABINET_CLEARANCE_M
            } else {
                PATH_CLEARANCE_M
            };
            grid.clearance_at(p) >= need
        }) && solids.iter().all(|w| !w.intersects(&Segment::new(pa, pb)))
    };
    let mut weights = vec![vec![0.0; n]; n];
    for a in 0..n {
        for b in a + 1..n {
            // Two cabinets are never joined directly.
            if cabinet[a].is_some() && cabinet[b].is_some() {
                continue;
            }
            if clear(a, b) {
                let w = (points[a].metric_distance(&points[b]) * 1000.0).round() / 1000.0;
                weights[a][b] = w;
                weights[b][a] = w;
            }
        }
    }
    prune(&mut weights);
    let pm = keep_connected(PointMap {
        points,
        cabinet,
        weights,
        backup: Vec::new(),
    })?;
    pm.validate()?;
    Ok(pm)
}

/// Leaves out every path that two others through a third point replace at
/// little extra length (the longest first).
fn prune(w: &mut [Vec<f64>]) {
    let n = w.len();
    let mut paths: Vec<(usize, usize)> = (0..n)
        .flat_map(|a| (a + 1..n).map(move |b| (a, b)))
        .filter(|&(a, b)| w[a][b] > 0.0)
        .collect();
    paths.sort_by(|x, y| w[y.0][y.1].total_cmp(&w[x.0][x.1]));
    for (a, c) in paths {
        let direct = w[a][c];
        let replaced = (0..n).any(|b| {
            b != a
                && b != c
                && w[a][b] > 0.0
                && w[b][c] > 0.0
                && w[a][b] + w[b][c] <= DETOUR_RATIO * direct
        });
        if replaced {
            w[a][c] = 0.0;
            w[c][a] = 0.0;
        }
    }
}

/// The points joined to the cabinets' points (every cabinet in one piece with
/// the most points); an error names a cabinet left apart.
fn keep_connected(pm: PointMap) -> Result<PointMap, String> {
    let n = pm.points.len();
    let mut part = vec![usize::MAX; n];
    let mut parts = 0;
    for s in 0..n {
        if part[s] != usize::MAX {
            continue;
        }
        let mut stack = vec![s];
        part[s] = parts;
        while let Some(i) = stack.pop() {
            for (j, p) in part.iter_mut().enumerate() {
                if pm.weights[i][j] > 0.0 && *p == usize::MAX {
                    *p = parts;
                    stack.push(j);
                }
            }
        }
        parts += 1;
    }
    let mut sizes = vec![0usize; parts];
    for &p in &part {
        sizes[p] += 1;
    }
    let main = (0..parts).max_by_key(|&p| sizes[p]).unwrap_or(0);
    if let Some(i) = (0..n).find(|&i| pm.cabinet[i].is_some() && part[i] != main) {
        return Err(format!(
            "cabinet {} cannot be reached: no path from its point ({:.2}, {:.2}) keeps {PATH_CLEARANCE_M} m from the walls",
            pm.cabinet[i].unwrap_or(0),
            pm.points[i].x,
            pm.points[i].y
        ));
    }
    let keep: Vec<usize> = (0..n).filter(|&i| part[i] == main).collect();
    Ok(PointMap {
        points: keep.iter().map(|&i| pm.points[i]).collect(),
        cabinet: keep.iter().map(|&i| pm.cabinet[i]).collect(),
        weights: keep
            .iter()
            .map(|&a| keep.iter().map(|&b| pm.weights[a][b]).collect())
            .collect(),
        backup: Vec::new(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    /// Every path keeps to the walls' margins and crosses none; every
    /// cabinet is reachable; every open doorway has a path through it.
    fn check(map: &Map, pm: &PointMap) {
        let n = pm.points.len();
        for (c, _) in map.cabinets.iter().enumerate() {
            let id = pm
                .cabinet_point(c as u32)
                .expect("a point for every cabinet");
            for from in 0..n {
                assert!(pm.connected(from, id), "cabinet {c} from point {from}");
            }
        }
        for a in 0..n {
            for b in a + 1..n {
                if pm.weights[a][b] <= 0.0 {
                    continue;
                }
                let s = Segment::new(pm.points[a], pm.points[b]);
                for w in map
                    .walls
                    .iter()
                    .chain(map.cabinets.iter().flat_map(|c| &c.sides))
                {
                    assert!(!w.intersects(&s), "path {a}-{b} through a wall");
                    assert!(
                        w.distance_to(&s) >= CABINET_CLEARANCE_M - 0.03,
                        "path {a}-{b}"
                    );
                }
            }
        }
        for (k, d) in map.doors.iter().enumerate() {
            let through = (0..n).any(|a| {
                (a + 1..n).any(|b| {
                    pm.weights[a][b] > 0.0
                        && d.intersects(&Segment::new(pm.points[a], pm.points[b]))
                })
            });
            assert!(through, "no path through door {k}");
        }
    }

    #[test]
    fn the_2019_hospital_gets_a_point_map_with_every_cabinet_reachable() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../maps");
        let map = Map::load(&dir.join("hospital-2019.json")).unwrap();
        let pm = build(&map).unwrap();
        check(&map, &pm);
        // The file it writes reads back as the same point map.
        let text = serde_json::to_string(&pm.to_json("built")).unwrap();
        let back = PointMap::parse(Path::new("built.json"), &text, Some(&map)).unwrap();
        assert_eq!((&back.cabinet, &back.weights), (&pm.cabinet, &pm.weights));
        for (a, b) in back.points.iter().zip(&pm.points) {
            assert!(a.metric_distance(b) < 1e-9, "{a:?} {b:?}");
        }
    }

    #[test]
    fn a_new_hospital_gets_one_too_and_a_walled_in_cabinet_is_named() {
        // Two 4 × 3 m rooms side by side, a 0.8 m doorway between them, a
        // cabinet against the far wall of each; PICO starts in the first.
        let json = r#"{
          "points": [
            {"x": 0, "y": 0}, {"x": 8.2, "y": 0}, {"x": 8.2, "y": 3}, {"x": 0, "y": 3},
            {"x": 4, "y": 0}, {"x": 4, "y": 1.1}, {"x": 4.2, "y": 1.1}, {"x": 4.2, "y": 0},
            {"x": 4, "y": 1.9}, {"x": 4, "y": 3}, {"x": 4.2, "y": 3}, {"x": 4.2, "y": 1.9},
            {"x": 0.6, "y": 2.6}, {"x": 1.0, "y": 2.6}, {"x": 1.0, "y": 3}, {"x": 0.6, "y": 3},
            {"x": 7.6, "y": 0.4}, {"x": 7.2, "y": 0.4}, {"x": 7.2, "y": 0}, {"x": 7.6, "y": 0},
            {"x": 1, "y": 0.5}, {"x": 2, "y": 0.5}, {"x": 2, "y": 1.5}, {"x": 1, "y": 1.5}
          ],
          "walls": [[0, 4], [7, 1], [1, 2], [2, 10], [9, 3], [3, 0],
                    [4, 5], [5, 6], [6, 7], [9, 8], [8, 11], [11, 10]],
          "cabinets": [[[12, 13], [13, 14], [14, 15], [15, 12]],
                       [[16, 17], [17, 18], [18, 19], [19, 16]]],
          "doors": [[5, 8]],
          "start_area": [[20, 21], [21, 22], [22, 23], [23, 20]]
        }"#;
        let map = Map::parse(Path::new("two-rooms.json"), json).unwrap();
        let pm = build(&map).unwrap();
        check(&map, &pm);
        // The doorway narrowed to 0.5 m: the second room's cabinet is cut off.
        let narrow = json
            .replace(r#"{"x": 4, "y": 1.9}"#, r#"{"x": 4, "y": 1.6}"#)
            .replace(r#"{"x": 4.2, "y": 1.9}"#, r#"{"x": 4.2, "y": 1.6}"#);
        let map = Map::parse(Path::new("narrow.json"), &narrow).unwrap();
        let e = build(&map).unwrap_err();
        assert!(e.contains("cabinet 1 cannot be reached"), "{e}");
    }
}
