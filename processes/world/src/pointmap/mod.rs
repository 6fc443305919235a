//! Point maps: the seed's graph of points PICO drives between in straight
//! lines, with path weights and backup paths.
//!
//! The file (`{"points": [{"id", "x", "y", "cabinet"}], "paths": [[a, b, w]],
//! "backup_paths": [[a, b]]}`) is held as the seed held it: a symmetric weight
//! matrix with a zero diagonal, where 0 means "no path". A cabinet point may
//! omit x and y; it is then placed in the middle of the region in front of its
//! cabinet's front.

use crate::geometry::Vec2;
use crate::{CABINET_REGION_DEPTH_M, Map, WorldError};
use serde::Deserialize;
use std::path::Path;

mod build;

pub use build::build;

/// The most points a point map may have (its weight matrix is n × n).
pub const MAX_POINTS: usize = 2000;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPoint {
    id: usize,
    x: Option<f64>,
    y: Option<f64>,
    cabinet: Option<u32>,
    #[serde(default, rename = "_comment")]
    _comment: Option<serde_json::Value>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPointMap {
    #[serde(default, rename = "_comment")]
    _comment: Option<serde_json::Value>,
    points: Vec<RawPoint>,
    paths: Vec<(usize, usize, f64)>,
    #[serde(default)]
    backup_paths: Vec<(usize, usize)>,
}

/// A validated point map.
#[derive(Debug, Clone, PartialEq)]
pub struct PointMap {
    /// Point positions, by id.
    pub points: Vec<Vec2>,
    /// The cabinet each point serves, by id.
    pub cabinet: Vec<Option<u32>>,
    /// The seed's weight matrix: `weights[a][b] = weights[b][a]` > 0 for a path, 0 for none.
    pub weights: Vec<Vec<f64>>,
    /// Backup paths, taken only when nothing else reaches the goal (weighted by length).
    pub backup: Vec<(usize, usize)>,
}

impl PointMap {
    /// Loads and validates a point map; cabinet points without a position are
    /// placed from `map`'s cabinets.
    pub fn load(path: &Path, map: Option<&Map>) -> Result<Self, WorldError> {
        let text = crate::read_text(path, crate::MAX_INPUT_BYTES)
            .map_err(|e| WorldError::read(path, e))?;
        Self::parse(path, &text, map)
    }

    /// Parses and validates point-map JSON read from `path`.
    pub fn parse(path: &Path, text: &str, map: Option<&Map>) -> Result<Self, WorldError> {
        let bad = |field: String, msg: String| WorldError::invalid(path, &field, msg);
        let raw: RawPointMap = serde_json::from_str(text).map_err(|e| {
            WorldError::invalid(
                path,
                "",
                format!("{e} (line {}, column {})", e.line(), e.column()),
            )
        })?;
        let n = raw.points.len();
        let mut points = vec![None; n];
        let mut cabinet = vec![None; n];
        for (i, p) in raw.points.iter().enumerate() {
            let field = format!("points[{i}]");
            if p.id >= n {
                return Err(bad(
                    format!("{field}.id"),
                    format!("id {} is out of range: ids must be 0..{n}", p.id),
                ));
            }
            if points[p.id].is_some() {
                return Err(bad(
                    format!("{field}.id"),
                    format!("id {} appears twice", p.id),
                ));
            }
            let pos = match (p.x, p.y, p.cabinet) {
                (Some(x), Some(y), _) if x.is_finite() && y.is_finite() => Vec2::new(x, y),
                (Some(_), Some(_), _) => return Err(bad(field, "expected finite x and y".into())),
                (None, None, Some(c)) => {
                    let cab = map
                        .and_then(|m| m.cabinets.get(c as usize))
                        .ok_or_else(|| {
                            bad(
                                format!("{field}.cabinet"),
                                format!(
                                    "cabinet {c} is not on the map, so the point needs x and y"
                                ),
                            )
                        })?;
                    cab.front_point(CABINET_REGION_DEPTH_M)
                }
                _ => {
                    return Err(bad(
                        field,
                        "expected both x and y, or neither with a cabinet".into(),
                    ));
                }
            };
            if let Some(m) = map {
                let (lo, hi) = m.bounds();
                if !(lo.x..=hi.x).contains(&pos.x) || !(lo.y..=hi.y).contains(&pos.y) {
                    return Err(bad(
                        field,
                        format!(
                            "({}, {}) lies outside the map's walls (x {} to {}, y {} to {} m)",
                            pos.x, pos.y, lo.x, hi.x, lo.y, hi.y
                        ),
                    ));
                }
                if let Some(c) = p.cabinet.filter(|&c| c as usize >= m.cabinets.len()) {
                    return Err(bad(
                        format!("{field}.cabinet"),
                        format!(
                            "cabinet {c} is not on the map: it has cabinets 0 to {}",
                            m.cabinets.len().saturating_sub(1)
                        ),
                    ));
                }
            }
            points[p.id] = Some(pos);
            cabinet[p.id] = p.cabinet;
        }
        let points: Vec<Vec2> = points.into_iter().flatten().collect();
        if n == 0 {
            return Err(bad("points".into(), "expected at least one point".into()));
        }
        if n > MAX_POINTS {
            return Err(bad(
                "points".into(),
                format!("{n} points: expected at most {MAX_POINTS}"),
            ));
        }
        if n > 1 && raw.paths.is_empty() {
            return Err(bad(
                "paths".into(),
                format!("no paths between the {n} points: expected at least one"),
            ));
        }
        let mut weights = vec![vec![0.0; n]; n];
        for (k, &(a, b, w)) in raw.paths.iter().enumerate() {
            let field = format!("paths[{k}]");
            if a >= n || b >= n {
                return Err(bad(
                    field,
                    format!("point {} is out of range: ids must be 0..{n}", a.max(b)),
                ));
            }
            if a == b {
                return Err(bad(
                    field,
                    format!("a path from {a} to itself: the matrix's diagonal must stay zero"),
                ));
            }
            if !(w.is_finite() && w > 0.0) {
                return Err(bad(
                    field,
                    format!("weight {w}: expected a positive number"),
                ));
            }
            if weights[a][b] != 0.0 {
                return Err(bad(
                    field,
                    format!("path {a}-{b} is given twice: expected each path once"),
                ));
            }
            weights[a][b] = w;
            weights[b][a] = w;
        }
        for (k, &(a, b)) in raw.backup_paths.iter().enumerate() {
            if a >= n || b >= n || a == b {
                return Err(bad(
                    format!("backup_paths[{k}]"),
                    format!("expected two distinct ids in 0..{n}"),
                ));
            }
        }
        let pm = Self {
            points,
            cabinet,
            weights,
            backup: raw.backup_paths,
        };
        pm.validate().map_err(|m| bad("paths".into(), m))?;
        // Every cabinet must be reachable from every point (backup paths allowed).
        for (id, c) in pm.cabinet.iter().enumerate() {
            if c.is_some() && (0..n).any(|from| !pm.connected(from, id)) {
                return Err(bad(
                    "points".into(),
                    format!("cabinet point {id} cannot be reached from every point"),
                ));
            }
        }
        Ok(pm)
    }

    /// The seed's checks on a weight matrix: square, symmetric, zero diagonal,
    /// no negative or non-finite weight.
    pub fn validate(&self) -> Result<(), String> {
        validate_matrix(&self.weights)
    }

    /// The point map as its file holds it (JSON): every point with its
    /// position, the paths with their weights, the backup paths.
    pub fn to_json(&self, comment: &str) -> serde_json::Value {
        let n = self.points.len();
        let points: Vec<serde_json::Value> = (0..n)
            .map(|i| {
                let mut p =
                    serde_json::json!({"id": i, "x": self.points[i].x, "y": self.points[i].y});
                if let Some(c) = self.cabinet[i] {
                    p["cabinet"] = c.into();
                }
                p
            })
            .collect();
        let paths: Vec<serde_json::Value> = (0..n)
            .flat_map(|a| (a + 1..n).map(move |b| (a, b)))
            .filter(|&(a, b)| self.weights[a][b] > 0.0)
            .map(|(a, b)| serde_json::json!([a, b, self.weights[a][b]]))
            .collect();
        serde_json::json!({
            "_comment": comment,
            "points": points,
            "paths": paths,
            "backup_paths": self.backup.iter().map(|&(a, b)| [a, b]).collect::<Vec<_>>(),
        })
    }

    /// Every path with a weight, as `(a, b)` with `a < b`.
    pub fn paths(&self) -> Vec<(usize, usize)> {
        let n = self.points.len();
        (0..n)
            .flat_map(|a| (a + 1..n).map(move |b| (a, b)))
            .filter(|&(a, b)| self.weights[a][b] > 0.0)
            .collect()
    }

    /// The point serving cabinet `c`.
    pub fn cabinet_point(&self, c: u32) -> Option<usize> {
        self.cabinet.iter().position(|&k| k == Some(c))
    }

    /// The point nearest to `p`.
    pub fn nearest(&self, p: Vec2) -> Option<usize> {
        (0..self.points.len()).min_by(|&a, &b| {
            self.points[a]
                .metric_distance(&p)
                .total_cmp(&self.points[b].metric_distance(&p))
        })
    }

    pub(crate) fn connected(&self, a: usize, b: usize) -> bool {
        let n = self.points.len();
        let mut seen = vec![false; n];
        let mut stack = vec![a];
        while let Some(i) = stack.pop() {
            if i == b {
                return true;
            }
            if std::mem::replace(&mut seen[i], true) {
                continue;
            }
            for (j, &was_seen) in seen.iter().enumerate() {
                let backup = self
                    .backup
                    .iter()
                    .any(|&(x, y)| (x, y) == (i, j) || (y, x) == (i, j));
                if !was_seen && (self.weights[i][j] > 0.0 || backup) {
                    stack.push(j);
                }
            }
        }
        false
    }
}

/// Checks a weight matrix as the seed did: square, symmetric, zero on the
/// diagonal, every weight finite and ≥ 0 (0 = no path).
pub fn validate_matrix(w: &[Vec<f64>]) -> Result<(), String> {
    let n = w.len();
    for (i, row) in w.iter().enumerate() {
        if row.len() != n {
            return Err(format!("row {i} has {} entries, expected {n}", row.len()));
        }
        if row[i] != 0.0 {
            return Err(format!(
                "d[{i},{i}] = {}: the diagonal must be zero",
                row[i]
            ));
        }
        for (j, &v) in row.iter().enumerate() {
            if !v.is_finite() || v < 0.0 {
                return Err(format!(
                    "d[{i},{j}] = {v}: weights must be finite and not negative"
                ));
            }
            if v != w[j][i] {
                return Err(format!(
                    "d[{i},{j}] = {v} but d[{j},{i}] = {}: the matrix must be symmetric",
                    w[j][i]
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hospital() -> (Map, PointMap) {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../maps");
        let map = Map::load(&dir.join("hospital-2019.json")).unwrap();
        let pm = PointMap::load(&dir.join("hospital-2019.points.json"), Some(&map)).unwrap();
        (map, pm)
    }

    #[test]
    fn the_seed_point_map_loads_with_cabinet_points_in_front_of_their_cabinets() {
        let (_, pm) = hospital();
        assert_eq!(pm.points.len(), 20);
        let paths = (0..20)
            .flat_map(|a| (a + 1..20).map(move |b| (a, b)))
            .filter(|&(a, b)| pm.weights[a][b] > 0.0)
            .count();
        assert_eq!(paths, 27);
        assert_eq!(pm.backup.len(), 3);
        // The seed's table: cabinet 0 at (0.4, 3.2), 1 at (0.4, 0.8), 2 at (0.4, 5.6), 3 at (6.3, 3.2).
        for (c, (x, y)) in [
            (0, (0.4, 3.2)),
            (1, (0.4, 0.8)),
            (2, (0.4, 5.6)),
            (3, (6.3, 3.2)),
        ] {
            let p = pm.points[pm.cabinet_point(c).unwrap()];
            assert!(
                (p.x - x).abs() < 1e-9 && (p.y - y).abs() < 1e-9,
                "cabinet {c}: {p:?}"
            );
        }
    }

    #[test]
    fn asymmetric_negative_and_diagonal_matrices_are_refused() {
        assert!(
            validate_matrix(&[vec![0.0, 1.0], vec![2.0, 0.0]])
                .unwrap_err()
                .contains("symmetric")
        );
        assert!(
            validate_matrix(&[vec![0.0, -1.0], vec![-1.0, 0.0]])
                .unwrap_err()
                .contains("not negative")
        );
        assert!(
            validate_matrix(&[vec![1.0, 0.0], vec![0.0, 0.0]])
                .unwrap_err()
                .contains("diagonal")
        );
        let file = |paths: &str| {
            PointMap::parse(
                Path::new("p.json"),
                &format!(
                    r#"{{"points": [{{"id": 0, "x": 0, "y": 0}}, {{"id": 1, "x": 1, "y": 0}}], "paths": {paths}}}"#
                ),
                None,
            )
        };
        let e = file("[[0, 1, 1.0], [1, 0, 2.0]]").unwrap_err().to_string();
        assert!(
            e.contains("p.json") && e.contains("`paths[1]`") && e.contains("given twice"),
            "{e}"
        );
        let e = file("[[0, 1, 1.0], [0, 1, 1.0]]").unwrap_err().to_string();
        assert!(e.contains("`paths[1]`") && e.contains("given twice"), "{e}");
        let e = file("[]").unwrap_err().to_string();
        assert!(e.contains("`paths`") && e.contains("no paths"), "{e}");
        let e = file("[[0, 1, -1.0]]").unwrap_err().to_string();
        assert!(e.contains("positive"), "{e}");
        let e = file("[[0, 0, 1.0]]").unwrap_err().to_string();
        assert!(e.contains("diagonal"), "{e}");
        let e = file("[[0, 5, 1.0]]").unwrap_err().to_string();
        assert!(e.contains("out of range"), "{e}");
    }
}
