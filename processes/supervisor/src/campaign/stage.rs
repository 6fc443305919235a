//! `--stage DIR`: copies what a campaign's runs read — the binaries, the
//! configuration folder, the scenario with its map and point map, and a
//! `--pointmap` — into DIR, so that nodes which see DIR but not this
//! machine's checkout can run it.
//!
//! DIR/bin holds `pico` and every `pico-*` executable, DIR/config the
//! configuration, DIR/inputs the scenario (its `map` and `pointmap` pointing
//! at the copies beside it) and the files it names.

use super::slurm::SlurmError;
use super::{CampaignError, CampaignRequest};
use std::path::{Path, PathBuf};

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> SlurmError + '_ {
    move |source| {
        SlurmError::Campaign(CampaignError::Io {
            path: path.to_owned(),
            source,
        })
    }
}

/// The executables of a build: `pico` and `pico-*` in `bin_dir`, by name.
pub fn binaries(bin_dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut names: Vec<PathBuf> = std::fs::read_dir(bin_dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let name = p.file_name().map(|n| n.to_string_lossy().into_owned());
            name.is_some_and(|n| (n == "pico" || n.starts_with("pico-")) && !n.contains('.'))
                && p.is_file()
        })
        .collect();
    names.sort();
    Ok(names)
}

/// Copies `req`'s binaries and inputs into `dir`; returns `req` as it reads
/// from there.
pub fn stage(req: &CampaignRequest, dir: &Path) -> Result<CampaignRequest, SlurmError> {
    let dir = std::path::absolute(dir).map_err(io(dir))?;
    let (bin, config, inputs) = (dir.join("bin"), dir.join("config"), dir.join("inputs"));
    for d in [&bin, &inputs] {
        std::fs::create_dir_all(d).map_err(io(d))?;
    }
    let from = req.pico.parent().unwrap_or(Path::new("."));
    for b in binaries(from).map_err(io(from))? {
        let to = bin.join(b.file_name().unwrap_or_default());
        std::fs::copy(&b, &to).map_err(io(&to))?;
    }
    copy_tree(&req.config_dir, &config)?;
    let scenario = stage_scenario(&req.scenario, &inputs)?;
    let mut run_args = req.run_args.clone();
    for i in 1..run_args.len() {
        if run_args[i - 1] == "--pointmap" {
            run_args[i] = copy_in(Path::new(&run_args[i]), &inputs)?
                .display()
                .to_string();
        }
    }
    Ok(CampaignRequest {
        scenario,
        run_args,
        pico: bin.join("pico"),
        config_dir: config,
        ..req.clone()
    })
}

/// Copies the folder `from` into `to`, files and folders only (a link is
/// not followed out of the folder).
fn copy_tree(from: &Path, to: &Path) -> Result<(), SlurmError> {
    std::fs::create_dir_all(to).map_err(io(to))?;
    for entry in std::fs::read_dir(from).map_err(io(from))? {
        let entry = entry.map_err(io(from))?;
        let kind = entry.file_type().map_err(io(from))?;
        let target = to.join(entry.file_name());
        if kind.is_dir() {
            copy_tree(&entry.path(), &target)?;
        } else if kind.is_file() {
            std::fs::copy(entry.path(), &target).map_err(io(&target))?;
        }
    }
    Ok(())
}

/// Copies `file` into `inputs`; returns the copy.
fn copy_in(file: &Path, inputs: &Path) -> Result<PathBuf, SlurmError> {
    let to = inputs.join(file.file_name().unwrap_or_default());
    std::fs::copy(file, &to).map_err(io(file))?;
    Ok(to)
}

/// Writes the scenario into `inputs` with its `map` and `pointmap` copied
/// beside it and named by their file names.
fn stage_scenario(scenario: &Path, inputs: &Path) -> Result<PathBuf, SlurmError> {
    let text =
        pico_world::read_text(scenario, pico_world::MAX_INPUT_BYTES).map_err(io(scenario))?;
    let mut table: toml::Table = toml::from_str(&text).map_err(|e| SlurmError::Folder {
        path: scenario.to_owned(),
        why: e.to_string(),
    })?;
    let here = scenario.parent().unwrap_or(Path::new("."));
    for key in ["map", "pointmap"] {
        if let Some(toml::Value::String(p)) = table.get(key) {
            let copy = copy_in(&here.join(p), inputs)?;
            let name = copy.file_name().unwrap_or_default().to_string_lossy();
            table.insert(key.into(), toml::Value::String(name.into_owned()));
        }
    }
    let to = inputs.join(scenario.file_name().unwrap_or_default());
    let text = toml::to_string(&table).map_err(|e| SlurmError::Folder {
        path: scenario.to_owned(),
        why: e.to_string(),
    })?;
    std::fs::write(&to, text).map_err(io(&to))?;
    Ok(to)
}
