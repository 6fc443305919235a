//! Reading input files safely: regular files only (a FIFO or a device is
//! refused instead of blocking or reading forever) and at most a size limit.

use std::io::Read;
use std::os::unix::fs::OpenOptionsExt;
use std::path::Path;

/// The largest map, point map, scenario or configuration file read: far
/// above any real one (the 2019 hospital map is 9 KB).
pub const MAX_INPUT_BYTES: u64 = 16 << 20;

/// Reads the text of the regular file `path`, refusing anything else and
/// anything longer than `limit` bytes, with an error saying which.
pub fn read_text(path: &Path, limit: u64) -> std::io::Result<String> {
    // O_NONBLOCK: opening a FIFO with no writer returns at once instead of
    // waiting; regular files ignore it.
    let file = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)?;
    let meta = file.metadata()?;
    if !meta.is_file() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file (a FIFO, device or directory is not read)",
        ));
    }
    if meta.len() > limit {
        return Err(too_long(limit));
    }
    let mut text = String::new();
    file.take(limit.saturating_add(1))
        .read_to_string(&mut text)?;
    if text.len() as u64 > limit {
        return Err(too_long(limit));
    }
    Ok(text)
}

fn too_long(limit: u64) -> std::io::Error {
    std::io::Error::new(
        std::io::ErrorKind::InvalidData,
        format!("longer than {limit} bytes, the most an input file may be"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_fifos_and_huge_files_are_refused_quickly() {
        let e = read_text(Path::new("/dev/zero"), MAX_INPUT_BYTES).unwrap_err();
        assert!(e.to_string().contains("not a regular file"), "{e}");
        let tmp = tempfile::tempdir().unwrap();
        let fifo = tmp.path().join("fifo");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        assert!(made.as_ref().is_ok_and(|s| s.success()), "mkfifo: {made:?}");
        let e = read_text(&fifo, MAX_INPUT_BYTES).unwrap_err();
        assert!(e.to_string().contains("not a regular file"), "{e}");
        let big = tmp.path().join("big");
        std::fs::write(&big, vec![b'a'; 2048]).unwrap();
        let e = read_text(&big, 1024).unwrap_err();
        assert!(e.to_string().contains("longer than"), "{e}");
        assert_eq!(read_text(&big, 4096).unwrap().len(), 2048);
    }
}
