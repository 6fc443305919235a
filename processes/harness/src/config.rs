//! Strict TOML configuration files.
//!
//! Every process's configuration is one serde struct with
//! `#[serde(deny_unknown_fields)]`, so a typo fails at startup. Errors name the
//! file, the line and column, the key and what was expected (toml's own
//! messages, which say "unknown field `x`, expected one of …").

use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};

/// Why a configuration file was refused.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file is not valid TOML or does not match the expected keys and types.
    #[error("{}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// toml's message: line, column, key and what was expected.
        message: String,
    },
    /// The values parsed but break a rule of the configuration.
    #[error("{}: `{key}` {message}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The key.
        key: String,
        /// What was expected.
        message: String,
    },
}

/// The allowed range of one numeric key: its dotted name (`hospital.cruise-mps`),
/// the lowest and the highest value.
#[derive(Debug, Clone, PartialEq)]
pub struct Range {
    /// The dotted key.
    pub key: String,
    /// The lowest value allowed.
    pub lo: f64,
    /// The highest value allowed.
    pub hi: f64,
}

/// `key` may be `lo` to `hi`.
pub fn range(key: &str, lo: f64, hi: f64) -> Range {
    Range {
        key: key.to_owned(),
        lo,
        hi,
    }
}

/// `ranges` with `section.` put before every key (a nested table).
pub fn within(section: &str, ranges: Vec<Range>) -> Vec<Range> {
    ranges
        .into_iter()
        .map(|r| Range {
            key: format!("{section}.{}", r.key),
            ..r
        })
        .collect()
}

/// A configuration whose every number has a declared range, so that a value
/// that parses but cannot be meant (`max-speed-mps = -1`, `1e308`) is refused
/// with its key. `config/README.md` gives the same ranges.
pub trait Bounded {
    /// Every numeric key with its range.
    fn ranges() -> Vec<Range>;
}

impl Bounded for () {
    fn ranges() -> Vec<Range> {
        Vec::new()
    }
}

/// Reads and parses `path` as `T`, every number checked against its range.
pub fn load<T: DeserializeOwned + Bounded>(path: &Path) -> Result<T, ConfigError> {
    let text = pico_files::read_text(path, pico_files::MAX_INPUT_BYTES).map_err(|source| {
        ConfigError::Read {
            path: path.to_owned(),
            source,
        }
    })?;
    parse_bounded(path, &text)
}

/// Parses `text` as `T` and checks every number given against `T`'s ranges.
pub fn parse_bounded<T: DeserializeOwned + Bounded>(
    path: &Path,
    text: &str,
) -> Result<T, ConfigError> {
    let value = parse(path, text)?;
    let table: toml::Table = parse(path, text)?;
    check_table(path, &table, "", "", &T::ranges())?;
    Ok(value)
}

/// Checks every number of `table` (keys shown as `shown…`, looked up as
/// `lookup…`: the items of an array share their array's ranges).
fn check_table(
    path: &Path,
    table: &toml::Table,
    shown: &str,
    lookup: &str,
    ranges: &[Range],
) -> Result<(), ConfigError> {
    for (k, v) in table {
        check_value(
            path,
            v,
            &format!("{shown}{k}"),
            &format!("{lookup}{k}"),
            ranges,
        )?;
    }
    Ok(())
}

fn check_value(
    path: &Path,
    v: &toml::Value,
    shown: &str,
    lookup: &str,
    ranges: &[Range],
) -> Result<(), ConfigError> {
    let number = match v {
        toml::Value::Table(t) => {
            return check_table(path, t, &format!("{shown}."), &format!("{lookup}."), ranges);
        }
        toml::Value::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                check_value(path, item, &format!("{shown}[{i}]"), lookup, ranges)?;
            }
            return Ok(());
        }
        toml::Value::Integer(i) => *i as f64,
        toml::Value::Float(f) => *f,
        _ => return Ok(()),
    };
    match ranges.iter().find(|r| r.key == lookup) {
        Some(r) if !(number.is_finite() && (r.lo..=r.hi).contains(&number)) => {
            Err(ConfigError::Invalid {
                path: path.to_owned(),
                key: shown.to_owned(),
                message: format!("is {number}: expected {} to {}", r.lo, r.hi),
            })
        }
        _ => Ok(()),
    }
}

/// For tests of a configuration type: every number of its defaults has a
/// declared range that holds the default, every declared range names a
/// number of the configuration, and `config/README.md` lists every range as
/// ``| `key` | lo to hi |``. Returns what is wrong, one line each.
pub fn range_gaps<T: serde::Serialize + Default + Bounded>() -> Vec<String> {
    let ranges = T::ranges();
    let mut gaps = undocumented(&ranges);
    let mut numbers = Vec::new();
    match toml::Table::try_from(T::default()) {
        Ok(t) => numbers_of(&t, "", &mut numbers),
        Err(e) => return vec![format!("the defaults do not serialise: {e}")],
    }
    for (key, v) in &numbers {
        match ranges.iter().find(|r| &r.key == key) {
            None => gaps.push(format!("`{key}` has no range")),
            Some(r) if !(r.lo..=r.hi).contains(v) => {
                gaps.push(format!(
                    "`{key}` default {v} lies outside {} to {}",
                    r.lo, r.hi
                ));
            }
            Some(_) => {}
        }
    }
    for r in &ranges {
        if !numbers.iter().any(|(k, _)| k == &r.key) {
            gaps.push(format!("the range of `{}` names no number", r.key));
        }
    }
    gaps
}

/// The ranges `config/README.md` does not list as ``| `key` | lo to hi |``.
pub fn undocumented(ranges: &[Range]) -> Vec<String> {
    let readme = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/README.md");
    let text = std::fs::read_to_string(&readme).unwrap_or_default();
    ranges
        .iter()
        .map(|r| format!("| `{}` | {} to {} |", r.key, r.lo, r.hi))
        .filter(|line| !text.contains(line.as_str()))
        .map(|line| format!("{} does not list {line}", readme.display()))
        .collect()
}

fn numbers_of(table: &toml::Table, prefix: &str, out: &mut Vec<(String, f64)>) {
    for (k, v) in table {
        let key = format!("{prefix}{k}");
        match v {
            toml::Value::Table(t) => numbers_of(t, &format!("{key}."), out),
            toml::Value::Integer(i) => out.push((key, *i as f64)),
            toml::Value::Float(f) => out.push((key, *f)),
            _ => {}
        }
    }
}

/// Parses `text` (read from `path`, used in messages) as `T`.
pub fn parse<T: DeserializeOwned>(path: &Path, text: &str) -> Result<T, ConfigError> {
    toml::from_str(text).map_err(|e| ConfigError::Parse {
        path: path.to_owned(),
        message: e.to_string().trim_end().to_owned(),
    })
}

/// Loads `path` when given, else returns `T::default()`.
pub fn load_or_default<T: DeserializeOwned + Default + Bounded>(
    path: Option<&Path>,
) -> Result<T, ConfigError> {
    path.map_or_else(|| Ok(T::default()), load)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Default, serde::Deserialize, serde::Serialize, PartialEq)]
    #[serde(rename_all = "kebab-case", deny_unknown_fields)]
    struct Demo {
        /// A rate.
        #[serde(default)]
        rate_hz: f64,
    }

    impl Bounded for Demo {
        fn ranges() -> Vec<Range> {
            vec![range("rate-hz", 0.0, 100.0)]
        }
    }

    #[test]
    fn numbers_outside_their_range_are_refused_with_the_key() {
        for bad in ["-1", "1e308", "101", "nan", "inf"] {
            let e = parse_bounded::<Demo>(Path::new("d.toml"), &format!("rate-hz = {bad}\n"))
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("d.toml") && e.contains("`rate-hz`") && e.contains("0 to 100"),
                "{e}"
            );
        }
        assert_eq!(
            parse_bounded::<Demo>(Path::new("d"), "rate-hz = 30")
                .unwrap()
                .rate_hz,
            30.0
        );
        // Covered, but (being a test type) not in config/README.md.
        let gaps = range_gaps::<Demo>();
        assert_eq!(gaps.len(), 1, "{gaps:?}");
        assert!(gaps[0].contains("| `rate-hz` | 0 to 100 |"), "{gaps:?}");
    }

    #[test]
    fn unknown_keys_are_named_with_the_file() {
        let err =
            parse::<Demo>(Path::new("demo.toml"), "rate-hz = 3.0\nrat-hz = 1.0\n").unwrap_err();
        let msg = err.to_string();
        assert!(msg.starts_with("demo.toml:"), "{msg}");
        assert!(msg.contains("unknown field `rat-hz`"), "{msg}");
        assert!(msg.contains("rate-hz"), "{msg}");
        assert!(msg.contains("line 2"), "{msg}");
    }

    #[test]
    fn wrong_types_say_what_was_expected() {
        let msg = parse::<Demo>(Path::new("d.toml"), "rate-hz = \"fast\"\n")
            .unwrap_err()
            .to_string();
        assert!(msg.contains("rate-hz") || msg.contains("line 1"), "{msg}");
        assert!(msg.contains("expected"), "{msg}");
    }

    #[test]
    fn a_missing_file_is_named() {
        let msg = load::<Demo>(Path::new("/nonexistent/x.toml"))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("/nonexistent/x.toml"), "{msg}");
    }

    #[test]
    fn default_without_a_file() {
        assert_eq!(load_or_default::<Demo>(None).unwrap(), Demo::default());
        assert_eq!(
            parse::<Demo>(Path::new("d"), "rate-hz = 2.5")
                .unwrap()
                .rate_hz,
            2.5
        );
    }
}
