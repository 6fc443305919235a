//! Files and directories only their owner can reach, made and opened without
//! following links, so that another local user can neither read a set's
//! files nor make a set write through a planted link.

use std::fs::{DirBuilder, File, OpenOptions};
use std::os::unix::fs::{DirBuilderExt, MetadataExt, OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};

/// Why a private directory or file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum PrivateError {
    /// It is there but not a plain directory of this user's (a link, a file,
    /// another owner, or writable by others).
    #[error(
        "{path}: {why}; refusing to use it (remove it, or set XDG_RUNTIME_DIR to a directory of yours)"
    )]
    Unsafe {
        /// The directory.
        path: PathBuf,
        /// What is wrong with it.
        why: String,
    },
    /// The system refused.
    #[error("cannot {what} {path}: {source}")]
    Io {
        /// The path.
        path: PathBuf,
        /// What was being done.
        what: &'static str,
        /// Why it failed.
        #[source]
        source: std::io::Error,
    },
}

/// This process's effective uid.
pub fn euid() -> u32 {
    // SAFETY: geteuid(2) has no preconditions and touches no memory.
    unsafe { libc::geteuid() }
}

/// The owner of `path` (not following a link), if it exists.
pub fn owner(path: &Path) -> Option<u32> {
    std::fs::symlink_metadata(path).ok().map(|m| m.uid())
}

/// What makes `path` unusable as a private directory, if anything.
fn unsafe_dir(path: &Path) -> Option<String> {
    let meta = match std::fs::symlink_metadata(path) {
        Ok(m) => m,
        Err(e) => return Some(format!("cannot be read ({e})")),
    };
    if meta.file_type().is_symlink() {
        return Some("is a symbolic link".into());
    }
    if !meta.is_dir() {
        return Some("is not a directory".into());
    }
    let me = euid();
    if meta.uid() != me {
        return Some(format!(
            "belongs to uid {}, not to you (uid {me})",
            meta.uid()
        ));
    }
    if meta.mode() & 0o077 != 0 {
        return Some(format!(
            "has mode {:o}; only its owner may reach it (0700)",
            meta.mode() & 0o777
        ));
    }
    None
}

/// Whether `path` is a directory of this user's that nobody else can reach.
pub fn is_private_dir(path: &Path) -> bool {
    unsafe_dir(path).is_none()
}

/// Makes directory `path` with mode 0700 (its parent must exist), or checks
/// that the one there is private.
pub fn ensure_dir(path: &Path) -> Result<(), PrivateError> {
    match DirBuilder::new().mode(0o700).create(path) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
        Err(source) => {
            return Err(PrivateError::Io {
                path: path.to_owned(),
                what: "create the directory",
                source,
            });
        }
    }
    match unsafe_dir(path) {
        None => Ok(()),
        Some(why) => Err(PrivateError::Unsafe {
            path: path.to_owned(),
            why,
        }),
    }
}

/// Opens `path` for writing, created with mode 0600, never through a link;
/// `truncate` empties it.
pub fn open_private(path: &Path, truncate: bool) -> Result<File, PrivateError> {
    OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(truncate)
        .mode(0o600)
        .custom_flags(libc::O_NOFOLLOW | libc::O_CLOEXEC)
        .open(path)
        .map_err(|source| PrivateError::Io {
            path: path.to_owned(),
            what: "open",
            source,
        })
}

/// Opens an existing `path` for reading, never through a link.
pub fn open_existing(path: &Path) -> std::io::Result<File> {
    OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NOFOLLOW | libc::O_CLOEXEC)
        .open(path)
}

/// Makes the file `path` (not a link) readable and writable by its owner only.
pub fn restrict(path: &Path) -> std::io::Result<()> {
    let file = open_existing(path)?;
    let mode = file.metadata()?.mode() & 0o777;
    if mode & 0o077 != 0 {
        file.set_permissions(std::fs::Permissions::from_mode(mode & 0o700))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_new_directory_is_private_and_a_link_is_refused() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("d");
        ensure_dir(&dir).unwrap();
        assert!(is_private_dir(&dir));
        ensure_dir(&dir).unwrap();
        let link = tmp.path().join("l");
        std::os::unix::fs::symlink(&dir, &link).unwrap();
        let e = ensure_dir(&link).unwrap_err();
        assert!(e.to_string().contains("symbolic link"), "{e}");
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o755)).unwrap();
        let e = ensure_dir(&dir).unwrap_err();
        assert!(e.to_string().contains("mode 755"), "{e}");
    }

    #[test]
    fn a_private_file_is_never_opened_through_a_link() {
        let tmp = tempfile::tempdir().unwrap();
        let victim = tmp.path().join("victim");
        std::fs::write(&victim, "keep").unwrap();
        let link = tmp.path().join("set.json");
        std::os::unix::fs::symlink(&victim, &link).unwrap();
        assert!(open_private(&link, true).is_err());
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep");
        let own = tmp.path().join("own");
        open_private(&own, true).unwrap();
        assert_eq!(std::fs::metadata(&own).unwrap().mode() & 0o777, 0o600);
    }
}
