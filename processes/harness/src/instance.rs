//! Instances: one namespace per process set, in a directory only its user
//! can reach.

use crate::private::{self, PrivateError};
use iceoryx2::prelude::*;
use std::path::PathBuf;

/// The longest instance name accepted anywhere (the real limit, which
/// depends on the base directory, is [`Instance::max_name_len`]).
pub const MAX_INSTANCE_LEN: usize = 32;

/// The longest base directory accepted (see [`Instance::base_dir`]); a
/// longer `$XDG_RUNTIME_DIR` is not used.
pub const MAX_BASE_LEN: usize = 24;

/// How many bytes the base directory and twice the name may take together.
/// iceoryx2's longest path, a Unix socket under the instance's directory,
/// holds the base once and the name twice (its directory and its file
/// prefix), in 107 bytes with its own 44. Measured: with the base
/// `/tmp/pico-0` (11 bytes) 26 characters work and 27 fail; the test
/// `the_longest_name_works_and_its_files_are_owner_only` checks the limit.
const PATH_BUDGET: usize = 63;

/// Why an instance cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum InstanceError {
    /// The name is empty or too long.
    #[error(
        "instance name `{0}` must have 1 to {1} characters (the most that fits iceoryx2's paths under {2})"
    )]
    Length(String, usize, String),
    /// The name has a character other than letters, digits, `-` and `_`.
    #[error("instance name `{0}` may hold only letters, digits, `-` and `_`")]
    Characters(String),
    /// A directory or file of the instance is not safe to use.
    #[error(transparent)]
    Private(#[from] PrivateError),
    /// Another user's shared memory carries this instance's prefix.
    #[error(
        "{path} belongs to uid {owner}, not to you (uid {me}): instance `{instance}` cannot be used safely; pick another name"
    )]
    ForeignMemory {
        /// The instance.
        instance: String,
        /// The shared-memory file.
        path: PathBuf,
        /// Its owner.
        owner: u32,
        /// This process's effective uid.
        me: u32,
    },
    /// Another set holds the instance.
    #[error(
        "instance `{0}` is in use by another set; stop it first (pico stop --instance {0}) or pick another name"
    )]
    Locked(String),
}

/// A process set's namespace.
///
/// Every iceoryx2 resource of the instance carries the prefix `pico_<name>.`
/// in `/dev/shm` (a name holds no `.`, so one instance's prefix never matches
/// another's) and lives below the directory `<base>/<name>/`, where `<base>`
/// is [`Instance::base_dir`]: a 0700 directory of the user's own. Two
/// instances using the same service names never see each other, and a
/// crashed set's leftovers are confined to its own instance.
#[derive(Debug, Clone)]
pub struct Instance {
    name: String,
    base: PathBuf,
    config: Config,
}

/// Holds an instance for one set while it lives (an advisory lock on a file
/// in the instance's directory, released when dropped or when the process
/// dies).
#[derive(Debug)]
pub struct InstanceLock {
    _file: std::fs::File,
}

impl Instance {
    /// The instance `name`, validated. Touches no file: [`Instance::prepare`]
    /// makes its directory.
    pub fn new(name: &str) -> Result<Self, InstanceError> {
        let base = Self::base_dir();
        let max = Self::max_name_len_under(&base);
        if name.is_empty() || name.len() > max {
            return Err(InstanceError::Length(
                name.to_owned(),
                max,
                base.display().to_string(),
            ));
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
        let root = format!("{}/{name}/", base.display());
        config.global.set_root_path(
            &Path::new(root.as_bytes()).map_err(|_| InstanceError::Characters(name.to_owned()))?,
        );
        Ok(Self {
            name: name.to_owned(),
            base,
            config,
        })
    }

    /// The directory below which this user's instances live:
    /// `$XDG_RUNTIME_DIR/pico` where that variable names a directory of the
    /// user's own that only they can reach, else `pico-<uid>` in the
    /// temporary directory (`$TMPDIR`, normally `/tmp`); either at most
    /// [`MAX_BASE_LEN`] bytes long, else `/tmp/pico-<uid>`.
    pub fn base_dir() -> PathBuf {
        let fits = |p: &PathBuf| p.is_absolute() && p.as_os_str().len() <= MAX_BASE_LEN;
        if let Some(xdg) = std::env::var_os("XDG_RUNTIME_DIR").map(PathBuf::from)
            && fits(&xdg.join("pico"))
            && private::is_private_dir(&xdg)
        {
            return xdg.join("pico");
        }
        let own = format!("pico-{}", private::euid());
        let tmp = std::env::temp_dir().join(&own);
        if fits(&tmp) {
            tmp
        } else {
            PathBuf::from("/tmp").join(own)
        }
    }

    /// The longest instance name that works under this user's base directory.
    pub fn max_name_len() -> usize {
        Self::max_name_len_under(&Self::base_dir())
    }

    fn max_name_len_under(base: &std::path::Path) -> usize {
        (PATH_BUDGET.saturating_sub(base.as_os_str().len()) / 2).min(MAX_INSTANCE_LEN)
    }

    /// The shared-memory file prefix of instance `name`.
    pub fn prefix_of(name: &str) -> String {
        format!("pico_{name}.")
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
    pub fn root_dir(&self) -> PathBuf {
        self.base.join(&self.name)
    }

    /// Makes the base and the instance directory (0700, without following
    /// links) or checks that they are this user's own and reachable by no
    /// one else, and that no shared memory of the instance belongs to
    /// another user. Call it before the instance's first iceoryx2 node.
    pub fn prepare(&self) -> Result<(), InstanceError> {
        private::ensure_dir(&self.base)?;
        private::ensure_dir(&self.root_dir())?;
        self.check_memory()
    }

    /// Refuses shared memory of this instance that another user owns (it
    /// could have been planted to break or spy on the set).
    pub fn check_memory(&self) -> Result<(), InstanceError> {
        let me = private::euid();
        for path in self.shm_paths() {
            if let Some(owner) = private::owner(&path)
                && owner != me
            {
                return Err(InstanceError::ForeignMemory {
                    instance: self.name.clone(),
                    path,
                    owner,
                    me,
                });
            }
        }
        Ok(())
    }

    /// Makes the instance's shared memory owner-only. iceoryx2 creates its
    /// node-counting segment readable and writable by everyone; nothing of a
    /// pico set needs another user, so the first node of a set closes it.
    pub fn restrict_memory(&self) {
        for path in self.shm_paths() {
            if let Err(e) = private::restrict(&path) {
                tracing::warn!(path = %path.display(), "cannot make owner-only: {e}");
            }
        }
    }

    /// Takes the instance for this process's set; fails when another set
    /// holds it. Prepares the instance first.
    pub fn lock(&self) -> Result<InstanceLock, InstanceError> {
        self.prepare()?;
        let path = self.root_dir().join("lock");
        let file = private::open_private(&path, false)?;
        match file.try_lock() {
            Ok(()) => Ok(InstanceLock { _file: file }),
            Err(std::fs::TryLockError::WouldBlock) => Err(InstanceError::Locked(self.name.clone())),
            Err(std::fs::TryLockError::Error(e)) => Err(PrivateError::Io {
                path,
                what: "lock",
                source: e,
            }
            .into()),
        }
    }

    /// Whether another set holds the instance right now.
    pub fn is_locked(&self) -> bool {
        let path = self.root_dir().join("lock");
        let Ok(file) = private::open_existing(&path) else {
            return false;
        };
        matches!(file.try_lock(), Err(std::fs::TryLockError::WouldBlock))
    }

    /// Writes `bytes` to the file `name` in the instance's directory, owner
    /// only, never through a link.
    pub fn write_file(&self, name: &str, bytes: &[u8]) -> Result<(), InstanceError> {
        self.prepare()?;
        let path = self.root_dir().join(name);
        let mut file = private::open_private(&path, true)?;
        std::io::Write::write_all(&mut file, bytes).map_err(|source| PrivateError::Io {
            path,
            what: "write",
            source,
        })?;
        Ok(())
    }

    /// Reads the file `name` of the instance's directory, if it is there and
    /// the directory is this user's own.
    pub fn read_file(&self, name: &str) -> Option<String> {
        if !private::is_private_dir(&self.base) || !private::is_private_dir(&self.root_dir()) {
            return None;
        }
        let path = self.root_dir().join(name);
        pico_files::read_text(&path, 1 << 20).ok()
    }

    /// Removes everything the instance left in `/dev/shm` and its directory.
    ///
    /// Only call this when no process of the instance runs any more (the
    /// supervisor does, after its set has stopped). Returns how many entries
    /// were removed.
    pub fn remove_leftovers(&self) -> std::io::Result<usize> {
        let mut removed = 0;
        for path in self.shm_paths() {
            match std::fs::remove_file(&path) {
                Ok(()) => removed += 1,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(e),
            }
        }
        let root = self.root_dir();
        // Never follow a link planted in place of the directory.
        if private::is_private_dir(&root) {
            match std::fs::remove_dir_all(&root) {
                Ok(()) => removed += 1,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(e),
            }
        }
        Ok(removed)
    }

    /// The names of the `/dev/shm` entries this instance currently holds.
    pub fn shm_entries(&self) -> Vec<String> {
        self.shm_paths()
            .iter()
            .filter_map(|p| p.file_name())
            .map(|n| n.to_string_lossy().into_owned())
            .collect()
    }

    fn shm_paths(&self) -> Vec<PathBuf> {
        let prefix = Self::prefix_of(&self.name);
        std::fs::read_dir("/dev/shm")
            .map(|entries| {
                entries
                    .flatten()
                    .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
                    .map(|e| e.path())
                    .collect()
            })
            .unwrap_or_default()
    }

    /// The instances of this user that have a directory now.
    pub fn list() -> Vec<String> {
        let base = Self::base_dir();
        if !private::is_private_dir(&base) {
            return Vec::new();
        }
        let mut names: Vec<String> = std::fs::read_dir(&base)
            .map(|entries| {
                entries
                    .flatten()
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .filter(|n| Self::new(n).is_ok())
                    .collect()
            })
            .unwrap_or_default();
        names.sort();
        names
    }

    /// Instances that have shared memory in `/dev/shm` owned by another
    /// user (their sets are invisible to this one).
    pub fn foreign() -> Vec<(String, u32)> {
        let me = private::euid();
        let mut out: Vec<(String, u32)> = Vec::new();
        for entry in std::fs::read_dir("/dev/shm")
            .into_iter()
            .flatten()
            .flatten()
        {
            let name = entry.file_name().to_string_lossy().into_owned();
            let Some(rest) = name.strip_prefix("pico_") else {
                continue;
            };
            let Some((inst, _)) = rest.split_once('.') else {
                continue;
            };
            if let Some(owner) = private::owner(&entry.path())
                && owner != me
                && !out.iter().any(|(n, _)| n == inst)
            {
                out.push((inst.to_owned(), owner));
            }
        }
        out.sort();
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_validated() {
        assert!(Instance::new("run-1_a").is_ok());
        assert!(matches!(Instance::new(""), Err(InstanceError::Length(..))));
        assert!(matches!(
            Instance::new("a/b"),
            Err(InstanceError::Characters(_))
        ));
        assert!(matches!(
            Instance::new("a.b"),
            Err(InstanceError::Characters(_))
        ));
        assert!(matches!(
            Instance::new("a b"),
            Err(InstanceError::Characters(_))
        ));
        let max = Instance::max_name_len();
        assert!(max >= 19, "{max}");
        assert!(Instance::new(&"x".repeat(max)).is_ok());
        let e = Instance::new(&"x".repeat(max + 1)).unwrap_err();
        assert!(
            e.to_string().contains(&format!("1 to {max} characters")),
            "{e}"
        );
    }

    #[test]
    fn prefix_and_root_follow_the_name() {
        let i = Instance::new("alpha").unwrap();
        assert_eq!(i.config().global.prefix.as_bytes(), b"pico_alpha.");
        assert_eq!(i.root_dir(), Instance::base_dir().join("alpha"));
    }

    #[test]
    fn one_prefix_never_matches_another_instance() {
        let q = Instance::prefix_of("q");
        let qx = Instance::prefix_of("q_x");
        assert!(!qx.starts_with(&q), "{qx} starts with {q}");
    }
}
