//! Instances: one namespace per process set.

use iceoryx2::prelude::*;

/// The longest instance name accepted.
pub const MAX_INSTANCE_LEN: usize = 48;

/// Why an instance name was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum InstanceError {
    /// The name is empty or too long.
    #[error("instance name `{0}` must have 1 to {MAX_INSTANCE_LEN} characters")]
    Length(String),
    /// The name has a character other than letters, digits, `-` and `_`.
    #[error("instance name `{0}` may hold only letters, digits, `-` and `_`")]
    Characters(String),
}

/// A process set's namespace.
///
/// Every iceoryx2 resource of the instance carries the prefix `pico_<name>_` in
/// `/dev/shm` and lives below the root directory `/tmp/pico/<name>/`, so two
/// instances using the same service names never see each other, and a crashed
/// set's leftovers are confined to its own instance.
#[derive(Debug, Clone)]
pub struct Instance {
    name: String,
    config: Config,
}

/// The directory below which every instance keeps its iceoryx2 files.
pub const INSTANCES_ROOT: &str = "/tmp/pico";

impl Instance {
    /// The instance `name`, validated.
    pub fn new(name: &str) -> Result<Self, InstanceError> {
        if name.is_empty() || name.len() > MAX_INSTANCE_LEN {
            return Err(InstanceError::Length(name.to_owned()));
        }
        if !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return Err(InstanceError::Characters(name.to_owned()));
        }
        let mut config = Config::default();
        // Both conversions take only validated ASCII of bounded length, so they
        // cannot fail; map the impossible error rather than unwrap.
        config.global.prefix = FileName::new(Self::prefix_of(name).as_bytes())
            .map_err(|_| InstanceError::Characters(name.to_owned()))?;
        let root = format!("{INSTANCES_ROOT}/{name}/");
        config.global.set_root_path(
            &Path::new(root.as_bytes()).map_err(|_| InstanceError::Characters(name.to_owned()))?,
        );
        Ok(Self {
            name: name.to_owned(),
            config,
        })
    }

    /// The shared-memory file prefix of instance `name`.
    pub fn prefix_of(name: &str) -> String {
        format!("pico_{name}_")
    }

    /// The instance name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The iceoryx2 configuration that confines resources to this instance.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The directory holding this instance's node and service files.
    pub fn root_dir(&self) -> std::path::PathBuf {
        std::path::Path::new(INSTANCES_ROOT).join(&self.name)
    }

    /// Removes everything the instance left in `/dev/shm` and its root directory.
    ///
    /// Only call this when no process of the instance runs any more (the
    /// supervisor does, after its set has stopped). Returns how many entries were
    /// removed.
    pub fn remove_leftovers(&self) -> std::io::Result<usize> {
        let prefix = Self::prefix_of(&self.name);
        let mut removed = 0;
        if let Ok(entries) = std::fs::read_dir("/dev/shm") {
            for entry in entries.flatten() {
                if entry.file_name().to_string_lossy().starts_with(&prefix) {
                    std::fs::remove_file(entry.path())?;
                    removed += 1;
                }
            }
        }
        match std::fs::remove_dir_all(self.root_dir()) {
            Ok(()) => removed += 1,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(e),
        }
        Ok(removed)
    }

    /// The names of the `/dev/shm` entries this instance currently holds.
    pub fn shm_entries(&self) -> Vec<String> {
        let prefix = Self::prefix_of(&self.name);
        std::fs::read_dir("/dev/shm")
            .map(|entries| {
                entries
                    .flatten()
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .filter(|n| n.starts_with(&prefix))
                    .collect()
            })
            .unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_validated() {
        assert!(Instance::new("run-1_a").is_ok());
        assert_eq!(
            Instance::new("").err(),
            Some(InstanceError::Length(String::new()))
        );
        assert!(matches!(
            Instance::new("a/b"),
            Err(InstanceError::Characters(_))
        ));
        assert!(matches!(
            Instance::new("a b"),
            Err(InstanceError::Characters(_))
        ));
        assert!(matches!(
            Instance::new(&"x".repeat(49)),
            Err(InstanceError::Length(_))
        ));
    }

    #[test]
    fn prefix_and_root_follow_the_name() {
        let i = Instance::new("alpha").unwrap();
        assert_eq!(i.config().global.prefix.as_bytes(), b"pico_alpha_");
        assert_eq!(i.root_dir(), std::path::Path::new("/tmp/pico/alpha"));
    }
}
