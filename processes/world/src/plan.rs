//! Route planning, the seed's "pathpoint route calculation": Dijkstra's
//! algorithm on the point map's weight matrix — a list of distances from the
//! start, updated point by point, remembering each point's predecessor, then
//! backtracked from the goal. Paths reported blocked are left out; backup
//! paths are used only when nothing else reaches the goal. The planner
//! process answers the mission with it; `pico plan` prints it.

use crate::PointMap;

/// A route: the points from start to goal, and its total weight.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Point ids, start first.
    pub points: Vec<usize>,
    /// Sum of the path weights (metres for the seed's map).
    pub length: f64,
    /// Whether a backup path was needed.
    pub uses_backup: bool,
}

fn blocked(blocked: &[(usize, usize)], a: usize, b: usize) -> bool {
    blocked
        .iter()
        .any(|&(x, y)| (x, y) == (a, b) || (y, x) == (a, b))
}

/// Dijkstra on a weight matrix (0 = no path), skipping `blocked` paths.
pub fn dijkstra(
    w: &[Vec<f64>],
    from: usize,
    to: usize,
    blocked_paths: &[(usize, usize)],
) -> Option<(Vec<usize>, f64)> {
    let n = w.len();
    if from >= n || to >= n {
        return None;
    }
    let mut dist = vec![f64::INFINITY; n];
    let mut prev = vec![usize::MAX; n];
    let mut done = vec![false; n];
    dist[from] = 0.0;
    for _ in 0..n {
        // The nearest point not yet settled.
        let Some(u) = (0..n)
            .filter(|&i| !done[i] && dist[i].is_finite())
            .min_by(|&a, &b| dist[a].total_cmp(&dist[b]))
        else {
            break;
        };
        done[u] = true;
        if u == to {
            break;
        }
        for v in 0..n {
            let weight = w[u][v];
            if weight > 0.0
                && !done[v]
                && !blocked(blocked_paths, u, v)
                && dist[u] + weight < dist[v]
            {
                dist[v] = dist[u] + weight;
                prev[v] = u;
            }
        }
    }
    if !dist[to].is_finite() {
        return None;
    }
    let mut route = vec![to];
    while let Some(&last) = route.last() {
        if last == from {
            break;
        }
        route.push(prev[last]);
    }
    route.reverse();
    Some((route, dist[to]))
}

/// The shortest route on the point map from `from` to `to`, avoiding the
/// `blocked` paths; backup paths (weighted by their length) only when no
/// other route exists.
pub fn plan(
    pm: &PointMap,
    from: usize,
    to: usize,
    blocked_paths: &[(usize, usize)],
) -> Option<Plan> {
    if let Some((points, length)) = dijkstra(&pm.weights, from, to, blocked_paths) {
        return Some(Plan {
            points,
            length,
            uses_backup: false,
        });
    }
    let mut w = pm.weights.clone();
    for &(a, b) in &pm.backup {
        if w[a][b] == 0.0 {
            let d = pm.points[a].metric_distance(&pm.points[b]);
            w[a][b] = d;
            w[b][a] = d;
        }
    }
    dijkstra(&w, from, to, blocked_paths).map(|(points, length)| Plan {
        points,
        length,
        uses_backup: true,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::path::Path;

    fn seed_map() -> PointMap {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../maps");
        let map = crate::Map::load(&dir.join("hospital-2019.json")).unwrap();
        PointMap::load(&dir.join("hospital-2019.points.json"), Some(&map)).unwrap()
    }

    #[test]
    fn the_seed_route_from_the_start_to_cabinet_0() {
        let p = plan(&seed_map(), 4, 0, &[]).unwrap();
        assert_eq!(p.points, vec![4, 6, 7, 8, 9, 11, 12, 13, 0]);
        assert!((p.length - (1.49 + 1.7 + 2.0 + 1.5 + 1.17 + 1.2 + 1.17 + 0.5)).abs() < 1e-9);
        assert!(!p.uses_backup);
    }

    #[test]
    fn with_the_door_on_path_14_15_closed_cabinet_1_is_reached_through_the_hallway() {
        let pm = seed_map();
        let direct = plan(&pm, 0, 1, &[]).unwrap();
        assert!(
            direct.points.windows(2).any(|w| w == [14, 15]),
            "{:?}",
            direct.points
        );
        let p = plan(&pm, 0, 1, &[(14, 15)]).unwrap();
        assert!(!p.points.windows(2).any(|w| w == [14, 15] || w == [15, 14]));
        assert!(
            p.points.contains(&8) && p.points.contains(&18),
            "via the hallway: {:?}",
            p.points
        );
    }

    #[test]
    fn backup_paths_only_when_nothing_else_reaches() {
        let pm = seed_map();
        // Blocking 7-8 and 8-19 cuts the right room off from the hallway's top;
        // 6-7 still reaches 7, so 7-9 (backup) is the way.
        let p = plan(&pm, 4, 2, &[(7, 8), (4, 5), (17, 18), (18, 19)]).unwrap();
        assert!(p.uses_backup, "{:?}", p.points);
        assert!(!plan(&pm, 4, 2, &[]).unwrap().uses_backup);
    }

    /// Brute force: the shortest simple path by exhaustive search.
    fn brute(w: &[Vec<f64>], from: usize, to: usize) -> Option<f64> {
        fn go(
            w: &[Vec<f64>],
            at: usize,
            to: usize,
            seen: &mut Vec<bool>,
            len: f64,
            best: &mut Option<f64>,
        ) {
            if at == to {
                *best = Some(best.map_or(len, |b: f64| b.min(len)));
                return;
            }
            for v in 0..w.len() {
                if w[at][v] > 0.0 && !seen[v] {
                    seen[v] = true;
                    go(w, v, to, seen, len + w[at][v], best);
                    seen[v] = false;
                }
            }
        }
        let mut seen = vec![false; w.len()];
        seen[from] = true;
        let mut best = None;
        go(w, from, to, &mut seen, 0.0, &mut best);
        best
    }

    proptest! {
        /// On random symmetric graphs Dijkstra finds a route exactly when one
        /// exists, its length equals the brute-force optimum, and the route is
        /// made of existing paths summing to that length.
        #[test]
        fn dijkstra_matches_brute_force(n in 2usize..8, edges in proptest::collection::vec((0usize..8, 0usize..8, 0.1f64..5.0), 0..20), from in 0usize..8, to in 0usize..8) {
            let (from, to) = (from % n, to % n);
            let mut w = vec![vec![0.0; n]; n];
            for (a, b, x) in edges {
                let (a, b) = (a % n, b % n);
                if a != b { w[a][b] = x; w[b][a] = x; }
            }
            let got = dijkstra(&w, from, to, &[]);
            let want = brute(&w, from, to);
            prop_assert_eq!(got.is_some(), want.is_some());
            if let (Some((route, len)), Some(best)) = (got, want) {
                prop_assert!((len - best).abs() < 1e-9);
                let sum: f64 = route.windows(2).map(|p| { assert!(w[p[0]][p[1]] > 0.0); w[p[0]][p[1]] }).sum();
                prop_assert!((sum - len).abs() < 1e-9);
                prop_assert_eq!(route[0], from);
                prop_assert_eq!(*route.last().unwrap(), to);
            }
        }
    }
}
