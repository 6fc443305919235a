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

/// Reads and parses `path` as `T`.
pub fn load<T: DeserializeOwned>(path: &Path) -> Result<T, ConfigError> {
    let text =
        read_capped(path, pico_world::MAX_INPUT_BYTES).map_err(|source| ConfigError::Read {
            path: path.to_owned(),
            source,
        })?;
    parse(path, &text)
}

/// Reads the regular file `path` (never a FIFO or device), at most `limit` bytes.
pub fn read_capped(path: &Path, limit: u64) -> std::io::Result<String> {
    pico_world::read_text(path, limit)
}

/// Parses `text` (read from `path`, used in messages) as `T`.
pub fn parse<T: DeserializeOwned>(path: &Path, text: &str) -> Result<T, ConfigError> {
    toml::from_str(text).map_err(|e| ConfigError::Parse {
        path: path.to_owned(),
        message: e.to_string().trim_end().to_owned(),
    })
}

/// Loads `path` when given, else returns `T::default()`.
pub fn load_or_default<T: DeserializeOwned + Default>(
    path: Option<&Path>,
) -> Result<T, ConfigError> {
    path.map_or_else(|| Ok(T::default()), load)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Default, serde::Deserialize, PartialEq)]
    #[serde(rename_all = "kebab-case", deny_unknown_fields)]
    struct Demo {
        /// A rate.
        #[serde(default)]
        rate_hz: f64,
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
