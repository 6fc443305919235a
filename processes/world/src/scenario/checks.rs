//! The checks a scenario's values go through: points, ranges, names,
//! polygons and the noise table, each naming the field and what was expected.

use crate::geometry::{Segment, Vec2, finite_vec};
use crate::{NoiseModel, WorldError};
use std::path::Path;

pub(crate) fn points(
    path: &Path,
    field: &str,
    raw: &[[f64; 2]],
    min: usize,
) -> Result<Vec<Vec2>, WorldError> {
    if raw.len() < min {
        return Err(WorldError::invalid(
            path,
            field,
            format!("expected at least {min} points [x, y], found {}", raw.len()),
        ));
    }
    raw.iter()
        .enumerate()
        .map(|(i, [x, y])| {
            let v = Vec2::new(*x, *y);
            if finite_vec(v) {
                Ok(v)
            } else {
                Err(WorldError::invalid(
                    path,
                    &format!("{field}[{i}]"),
                    "expected finite numbers",
                ))
            }
        })
        .collect()
}

/// `v` when it lies in `lo..=hi` (a finite number), else an error naming
/// `field` and the range.
pub(crate) fn in_range(
    path: &Path,
    field: &str,
    v: f64,
    lo: f64,
    hi: f64,
    unit: &str,
) -> Result<f64, WorldError> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(WorldError::invalid(
            path,
            field,
            format!("expected {lo} to {hi}{unit}, found {v}"),
        ))
    }
}

/// The longest scenario name (it names the output folder).
const MAX_NAME_LEN: usize = 64;

/// A name that is safe in a folder name and on a terminal: letters, digits,
/// `-`, `_` and `.`, not starting with `.`.
pub(super) fn check_name(path: &Path, name: &str) -> Result<(), WorldError> {
    let ok = !name.is_empty()
        && name.chars().count() <= MAX_NAME_LEN
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_alphanumeric() || matches!(c, '-' | '_' | '.'));
    if ok {
        Ok(())
    } else {
        Err(WorldError::invalid(
            path,
            "name",
            format!(
                "{}: expected 1 to {MAX_NAME_LEN} letters, digits, `-`, `_` or `.` (it names the output folder)",
                name.escape_debug()
            ),
        ))
    }
}

/// Refuses a polygon whose edges cross each other.
pub(super) fn simple_polygon(path: &Path, field: &str, polygon: &[Vec2]) -> Result<(), WorldError> {
    let n = polygon.len();
    let edge = |i: usize| Segment::new(polygon[i], polygon[(i + 1) % n]);
    for i in 0..n {
        for j in i + 1..n {
            // Neighbouring edges share a vertex; only the others may not meet.
            if j == i + 1 || (i == 0 && j == n - 1) {
                continue;
            }
            if edge(i).intersects(&edge(j)) {
                return Err(WorldError::invalid(
                    path,
                    field,
                    format!(
                        "edges {i} and {j} cross: expected a polygon that does not cross itself"
                    ),
                ));
            }
        }
    }
    Ok(())
}

pub(super) fn finite(
    path: &Path,
    field: &str,
    v: f64,
    what: &str,
    ok: bool,
) -> Result<f64, WorldError> {
    if v.is_finite() && ok {
        Ok(v)
    } else {
        Err(WorldError::invalid(
            path,
            field,
            format!("expected {what}, found {v}"),
        ))
    }
}

/// The noise model: a profile (`real-pico` when omitted, or `clean`) with any
/// of its values overridden.
pub(super) fn noise(path: &Path, table: Option<toml::Table>) -> Result<NoiseModel, WorldError> {
    let Some(mut table) = table else {
        return Ok(NoiseModel::REAL_PICO);
    };
    let base = match table.remove("profile") {
        None => NoiseModel::REAL_PICO,
        Some(toml::Value::String(s)) if s == "real-pico" => NoiseModel::REAL_PICO,
        Some(toml::Value::String(s)) if s == "clean" => NoiseModel::CLEAN,
        Some(other) => {
            return Err(WorldError::invalid(
                path,
                "noise.profile",
                format!("expected \"real-pico\" or \"clean\", found {other}"),
            ));
        }
    };
    let mut merged = toml::Table::try_from(base)
        .map_err(|e| WorldError::invalid(path, "noise", e.to_string()))?;
    for (k, v) in table {
        if !merged.contains_key(&k) {
            let known: Vec<_> = merged.keys().cloned().collect();
            return Err(WorldError::invalid(
                path,
                &format!("noise.{k}"),
                format!(
                    "unknown key; expected `profile` or one of {}",
                    known.join(", ")
                ),
            ));
        }
        merged.insert(k, v);
    }
    let model: NoiseModel = merged.try_into().map_err(|e: toml::de::Error| {
        WorldError::invalid(path, "noise", e.to_string().trim_end().to_owned())
    })?;
    for ((name, v), (_, lo, hi)) in model.values().into_iter().zip(NoiseModel::RANGES) {
        in_range(path, &format!("noise.{name}"), v, lo, hi, "")?;
    }
    Ok(model)
}
