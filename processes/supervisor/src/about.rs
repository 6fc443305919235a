//! What a running set is about (its set, scenario, seed and map), written by its
//! supervisor beside the instance's iceoryx2 files, so that a tap attached
//! later can draw the map (`pico tap view`) or note the scenario in a
//! recording without being told.

use pico_harness::Instance;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// The file's name in the instance's directory.
const FILE: &str = "set.json";

/// What a running set is about.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct About {
    /// The set's name.
    pub set: String,
    /// The scenario the base runs, if it runs one.
    pub scenario: Option<PathBuf>,
    /// The map of that scenario.
    pub map: Option<PathBuf>,
    /// The scenario's seed, if it runs one.
    #[serde(default)]
    pub seed: Option<u64>,
}

impl About {
    /// Writes it for `instance`, owner only and never through a link (a
    /// failure is logged: a tap then just knows less).
    pub fn write(&self, instance: &Instance) {
        let written = serde_json::to_string_pretty(self)
            .map_err(|e| e.to_string())
            .and_then(|json| {
                instance
                    .write_file(FILE, (json + "\n").as_bytes())
                    .map_err(|e| e.to_string())
            });
        if let Err(e) = written {
            tracing::warn!("cannot note what the set is about: {e}");
        }
    }

    /// What the set running in `instance` is about, if its supervisor said.
    pub fn read(instance: &Instance) -> Option<Self> {
        serde_json::from_str(&instance.read_file(FILE)?).ok()
    }
}
