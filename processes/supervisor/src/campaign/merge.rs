//! `pico campaign merge`: the shard files of a Slurm campaign's folder made
//! one results file, as a local campaign would have written it: each seed
//! once, by seed. Shards of different builds, or run with a different
//! scenario or flags, do not make one campaign and are refused.

use super::slurm::{Manifest, shard_file};
use super::{CampaignError, RunLine, once_per_seed, read_results, seeds};
use std::io::Write;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};

/// Why shards cannot be merged.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// Two shards disagree on what ran them.
    #[error(
        "the shards are not one campaign: {} has runs of {what} `{a}`, {} of {what} `{b}`",
        a_file.display(),
        b_file.display()
    )]
    Mixed {
        /// `build` or `scenario and flags`.
        what: &'static str,
        /// One value.
        a: String,
        /// The file it is in.
        a_file: PathBuf,
        /// The other.
        b: String,
        /// The file it is in.
        b_file: PathBuf,
    },
    /// A shard file is unreadable.
    #[error(transparent)]
    Campaign(#[from] CampaignError),
}

/// The merged campaign.
#[derive(Debug, Clone)]
pub struct Merged {
    /// Each seed's line, by seed.
    pub lines: Vec<RunLine>,
    /// Seeds of the campaign no shard has yet.
    pub missing: Vec<u64>,
    /// Lines left out because their seed was there already (a task rerun).
    pub duplicates: usize,
}

/// Merges the shard files of `folder`'s campaign `m`.
pub fn merge(folder: &Path, m: &Manifest) -> Result<Merged, MergeError> {
    let mut all = Vec::new();
    // The first (build, flags) seen, and where.
    let mut first: Option<(String, String, PathBuf)> = None;
    for task in 1..=m.tasks {
        let file = shard_file(folder, task);
        for line in read_results(&file)? {
            let build = line.build.clone().unwrap_or_else(|| "unknown".into());
            let flags = line.flags.clone().unwrap_or_else(|| "unknown".into());
            match &first {
                None => first = Some((build, flags, file.clone())),
                Some((b, f, at)) => {
                    let differs = if *b != build {
                        Some(("build", b, build))
                    } else if *f != flags {
                        Some(("scenario and flags", f, flags))
                    } else {
                        None
                    };
                    if let Some((what, a, b)) = differs {
                        return Err(MergeError::Mixed {
                            what,
                            a: a.clone(),
                            a_file: at.clone(),
                            b,
                            b_file: file,
                        });
                    }
                }
            }
            all.push(line);
        }
    }
    let n = all.len();
    let mut lines = once_per_seed(all);
    let duplicates = n - lines.len();
    let wanted = seeds(m.seed, m.runs, None);
    let set: std::collections::BTreeSet<u64> = wanted.iter().copied().collect();
    lines.retain(|l| set.contains(&l.seed));
    lines.sort_by_key(|l| l.seed);
    let have: std::collections::BTreeSet<u64> = lines.iter().map(|l| l.seed).collect();
    let missing = wanted.into_iter().filter(|s| !have.contains(s)).collect();
    Ok(Merged {
        lines,
        missing,
        duplicates,
    })
}

/// Writes `lines` to `path` as a results file: a new file renamed into
/// place, so a failed write leaves nothing half written and a link at
/// `path` is replaced, not followed.
pub fn write(path: &Path, lines: &[RunLine]) -> Result<(), CampaignError> {
    let err = |source| CampaignError::Io {
        path: path.to_owned(),
        source,
    };
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(err)?;
    }
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(format!(".{}.part", std::process::id()));
    let tmp = PathBuf::from(tmp);
    let _ = std::fs::remove_file(&tmp);
    let written = (|| {
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .mode(0o644)
            .custom_flags(libc::O_NOFOLLOW | libc::O_CLOEXEC)
            .open(&tmp)?;
        let mut text = String::new();
        for l in lines {
            text.push_str(&serde_json::to_string(l).unwrap_or_default());
            text.push('\n');
        }
        f.write_all(text.as_bytes())?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written.map_err(err)
}
