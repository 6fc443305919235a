//! Maps each subcommand to the library and its errors to exit statuses:
//! 0 success, 1 mission failed or a runtime error, 2 bad input.

use crate::cli::{Cli, Cmd};
use pico_ipc_types::ControlKind;
use pico_supervisor::{client, run};
use std::path::PathBuf;
use std::process::ExitCode;

pub(crate) fn bin_dir() -> PathBuf {
    std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(PathBuf::from))
        .unwrap_or_else(|| PathBuf::from("."))
}

fn config_dir(cli: &Option<PathBuf>) -> PathBuf {
    if let Some(d) = cli {
        return d.clone();
    }
    let here = PathBuf::from("config");
    if here.is_dir() {
        return here;
    }
    // target/<profile>/pico → the workspace's config/
    bin_dir().join("../../config")
}

/// What a command-line tool says when it fails: `error: …`, once and
/// plainly, on stderr (the set's own logs keep the log format).
#[allow(clippy::print_stderr)]
pub(crate) fn error(e: &dyn std::fmt::Display) {
    eprintln!("error: {e}");
}

/// An error with its causes on one line, each cause only once: most of
/// pico's errors already say their cause, which anyhow's chain would repeat.
fn with_causes(e: &anyhow::Error) -> String {
    let mut text = e.to_string();
    for cause in e.chain().skip(1) {
        let cause = cause.to_string();
        if !text.contains(&cause) {
            text.push_str(": ");
            text.push_str(&cause);
        }
    }
    text
}

pub(crate) fn fail(e: &anyhow::Error) -> ExitCode {
    let bad = e.downcast_ref::<run::BadInput>().is_some();
    error(&with_causes(e));
    ExitCode::from(if bad { 2 } else { 1 })
}

/// Runs the subcommand.
pub fn dispatch(cli: Cli) -> ExitCode {
    let config = config_dir(&cli.config_dir);
    match cli.command {
        Cmd::Run {
            scenario,
            cabinets,
            seed,
            realtime,
            spin_us,
            report,
            picture,
            trace,
            instance,
            set,
            localiser,
            swap_at,
            chaos,
            record,
            pointmap,
            check,
        } => {
            let req = run::RunRequest {
                scenario,
                set,
                cabinets,
                seed,
                realtime,
                report,
                picture,
                trace,
                instance,
                localiser,
                swap_at,
                chaos,
                record,
                pointmap,
                spin_us,
                config_dir: config,
                bin_dir: bin_dir(),
            };
            if check {
                return match run::check(&req) {
                    Ok(()) => {
                        pico_supervisor::say!("every input of {} is valid", req.scenario.display());
                        ExitCode::SUCCESS
                    }
                    Err(e) => fail(&e),
                };
            }
            match run::run(&req) {
                Ok(r) => ExitCode::from(r.exit),
                Err(e) => fail(&e),
            }
        }
        Cmd::Up(req) => match run::up(&req, &config, &bin_dir()) {
            Ok(outcome) => {
                pico_supervisor::say!("the set stopped: {:?}", outcome.cause);
                match outcome.cause {
                    pico_supervisor::supervise::StopCause::Intensity(_)
                    | pico_supervisor::supervise::StopCause::StartFailed(_)
                    | pico_supervisor::supervise::StopCause::BaseFailed(_) => ExitCode::FAILURE,
                    _ => ExitCode::SUCCESS,
                }
            }
            Err(e) => fail(&e),
        },
        Cmd::Plan {
            pointmap,
            from,
            to,
            block,
            map,
        } => plan(&pointmap, from, to, &block, map),
        Cmd::Compare { old, new } => compare(&old, &new),
        Cmd::Tap { what, instance } => tap(what, instance.as_deref(), config),
        Cmd::Stop { instance } => control(instance.as_deref(), ControlKind::Stop, ""),
        Cmd::Status { instance, json } => control(
            instance.as_deref(),
            if json {
                ControlKind::StatusJson
            } else {
                ControlKind::Status
            },
            "",
        ),
        Cmd::Restart { name, instance } => {
            control(instance.as_deref(), ControlKind::Restart, &name)
        }
        Cmd::Pointmap { map, out } => match run::pointmap(&map, out.as_deref()) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => fail(&e),
        },
        Cmd::Campaign(args) => crate::campaign_cmd::campaign(args, config),
        Cmd::Swap {
            worker,
            variant,
            instance,
        } => match client::swap(instance.as_deref(), &worker, &variant) {
            Ok(text) => {
                pico_supervisor::say!("{}", text.trim_end());
                ExitCode::SUCCESS
            }
            Err(e) => fail(&e.into()),
        },
    }
}

fn control(instance: Option<&str>, kind: ControlKind, name: &str) -> ExitCode {
    match client::control(instance, kind, name) {
        Ok(text) => {
            pico_supervisor::say!("{}", text.trim_end());
            ExitCode::SUCCESS
        }
        Err(e) => {
            error(&e);
            ExitCode::FAILURE
        }
    }
}

fn plan(
    pointmap: &std::path::Path,
    from: usize,
    to: usize,
    block: &[String],
    map: Option<PathBuf>,
) -> ExitCode {
    let bad = |msg: String| {
        error(&msg);
        ExitCode::from(2)
    };
    let mut blocked = Vec::new();
    for b in block {
        let parsed = b
            .split_once('-')
            .and_then(|(a, c)| Some((a.trim().parse().ok()?, c.trim().parse().ok()?)));
        match parsed {
            Some(p) => blocked.push(p),
            None => return bad(format!("--block {b}: expected two point ids as A-B")),
        }
    }
    let map_path = map.or_else(|| {
        let name = pointmap.file_name()?.to_str()?;
        let stem = name.strip_suffix(".points.json")?;
        let sibling = pointmap.with_file_name(format!("{stem}.json"));
        sibling.exists().then_some(sibling)
    });
    let map = match map_path.map(|p| pico_world::Map::load(&p)).transpose() {
        Ok(m) => m,
        Err(e) => return bad(e.to_string()),
    };
    let pm = match pico_world::PointMap::load(pointmap, map.as_ref()) {
        Ok(pm) => pm,
        Err(e) => return bad(e.to_string()),
    };
    let n = pm.points.len();
    if let Some(p) = [from, to]
        .into_iter()
        .chain(blocked.iter().flat_map(|&(a, b)| [a, b]))
        .find(|&p| p >= n)
    {
        return bad(format!(
            "point {p} does not exist: the point map {} has points 0..{n}",
            pointmap.display()
        ));
    }
    match pico_world::plan::plan(&pm, from, to, &blocked) {
        Some(p) => {
            let route: Vec<String> = p.points.iter().map(usize::to_string).collect();
            pico_supervisor::say!("{}", route.join("-"));
            pico_supervisor::say!(
                "length {:.2}{}",
                p.length,
                if p.uses_backup {
                    " (uses a backup path)"
                } else {
                    ""
                }
            );
            ExitCode::SUCCESS
        }
        None => {
            pico_supervisor::say!("no route from {from} to {to}");
            ExitCode::FAILURE
        }
    }
}

/// `pico tap …`.
fn tap(what: crate::cli::TapCmd, instance: Option<&str>, config: PathBuf) -> ExitCode {
    use crate::cli::TapCmd;
    use pico_tap as tap;
    let result = match what {
        TapCmd::List => tap::hz(instance, &[], 1, false).map(|()| ExitCode::SUCCESS),
        TapCmd::Echo {
            services,
            count,
            json,
        } => tap::echo(instance, &services, count, json).map(|()| ExitCode::SUCCESS),
        TapCmd::Hz { services, rounds } => {
            tap::hz(instance, &services, rounds, rounds != 1).map(|()| ExitCode::SUCCESS)
        }
        TapCmd::Record {
            file,
            services,
            seconds,
            scenario,
            hold_lockstep,
        } => {
            let req = tap::record::RecordRequest {
                file,
                services,
                seconds,
                scenario,
                seed: None,
                hold_lockstep,
            };
            tap::record::record(instance, &req).map(|s| {
                pico_supervisor::say!(
                    "recorded {} samples ({:.1} MB) into {}",
                    s.records,
                    s.bytes as f64 / 1e6,
                    req.file.display()
                );
                for (service, n) in &s.lost {
                    pico_supervisor::say!("lost {n} samples of {service} (the recorder fell behind)");
                }
                // A recording with gaps is not what was asked for.
                if s.lost.is_empty() {
                    ExitCode::SUCCESS
                } else {
                    ExitCode::from(1)
                }
            })
        }
        TapCmd::View { map } => {
            tap::view::view(instance, map.as_deref()).map(|()| ExitCode::SUCCESS)
        }
        TapCmd::Export { file, mcap } => tap::mcap::export(&file, &mcap).map(|e| {
            if let Some(at) = e.truncated_at {
                pico_supervisor::say!("notice: {} ends inside a record at byte {at}; exported the whole records before it", file.display());
            }
            pico_supervisor::say!(
                "exported {} samples as {} messages ({:.1} MB) into {}",
                e.samples,
                e.messages.values().sum::<u64>(),
                e.bytes as f64 / 1e6,
                mcap.display()
            );
            ExitCode::SUCCESS
        }),
        TapCmd::Foxglove {
            port,
            bind,
            allow_origin,
        } => {
            let req = tap::live::LiveRequest {
                bind,
                port,
                allow_origins: allow_origin,
            };
            tap::live::serve(instance, &req)
                .map(|()| ExitCode::SUCCESS)
        }
        TapCmd::Info { file } => tap::replay::info(&file).map(|info| {
            pico_supervisor::say_raw!("{info}");
            if let Some(n) = tap::replay::truncation_notice(&file, &info) {
                pico_supervisor::say!("notice: {n}");
            }
            ExitCode::SUCCESS
        }),
        TapCmd::Replay {
            file,
            speed,
            set,
            localiser,
            map,
            report,
        } => {
            let req = tap::replay::ReplayRequest {
                file,
                speed,
                instance: instance.map(str::to_owned),
                set,
                localiser,
                map,
                report,
                config_dir: config,
                bin_dir: bin_dir(),
            };
            tap::replay::replay(&req).map(|r| {
                pico_supervisor::say_raw!("{}", r.report);
                let verdict = if r.report.compared.values().all(|c| c.recorded == 0) {
                    "the recording holds none of the set's outputs: nothing to compare"
                } else if r.equal {
                    "the replayed outputs equal the recorded ones"
                } else {
                    "the replayed outputs differ from the recorded ones"
                };
                pico_supervisor::say!("{verdict}; comparison: {}", r.report_path.display());
                ExitCode::from(if r.equal { 0 } else { 1 })
            })
        }
        TapCmd::Graph { set, dot } => return graph(&set, dot, &config),
        TapCmd::Play {
            file,
            live,
            await_service,
            speed,
            report,
        } => {
            let req = tap::play::PlayRequest {
                file,
                live,
                await_service,
                speed,
                report,
            };
            tap::play::play(&req).map(|_| ExitCode::SUCCESS)
        }
    };
    result.unwrap_or_else(|e| {
        error(&e);
        ExitCode::from(if e.is_bad_input() { 2 } else { 1 })
    })
}

/// `pico compare`: reports key by key, less the wall clock.
fn compare(old: &std::path::Path, new: &std::path::Path) -> ExitCode {
    let pairs: Vec<(PathBuf, PathBuf)> = if old.is_dir() {
        let mut names: Vec<PathBuf> = match std::fs::read_dir(old) {
            Ok(d) => d
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "json"))
                // The point map `pico run` builds beside a hospital
                // report is not a report.
                .filter(|p| !p.to_string_lossy().ends_with(".pointmap.json"))
                .collect(),
            Err(e) => {
                error(&format!("{}: {e}", old.display()));
                return ExitCode::from(2);
            }
        };
        names.sort();
        names
            .into_iter()
            .map(|p| {
                let theirs = new.join(p.file_name().unwrap_or_default());
                (p, theirs)
            })
            .collect()
    } else {
        vec![(old.to_owned(), new.to_owned())]
    };
    use pico_world::report::compare;
    let load = |p: &std::path::Path| -> Result<serde_json::Value, String> {
        let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
        let v: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| format!("{}: not a run report: {e}", p.display()))?;
        compare::check(&v).map_err(|e| format!("{}: not a run report: {e}", p.display()))?;
        Ok(v)
    };
    let mut differ = 0;
    for (a, b) in &pairs {
        let (ra, rb) = match (load(a), load(b)) {
            (Ok(x), Ok(y)) => (x, y),
            (Err(e), _) | (_, Err(e)) => {
                error(&e);
                return ExitCode::from(2);
            }
        };
        let d = compare::differences(&ra, &rb);
        let note = if d.only_one_empty.is_empty() {
            String::new()
        } else {
            format!(" ({} in one only, empty)", d.only_one_empty.join(", "))
        };
        if d.same() {
            pico_supervisor::say!("same: {} = {}{note}", a.display(), b.display());
        } else {
            differ += 1;
            let mut keys = d.changed;
            keys.extend(d.only_one.iter().map(|k| format!("{k} (in one only)")));
            pico_supervisor::say!(
                "differ: {} / {}: {}{note}",
                a.display(),
                b.display(),
                keys.join(", ")
            );
        }
    }
    pico_supervisor::say!("{} of {} the same", pairs.len() - differ, pairs.len());
    ExitCode::from(u8::from(differ > 0))
}

/// `pico tap graph`: the set's ring, checked, as text or DOT. A set that
/// does not load, or holds a process the ring does not know, is bad input.
fn graph(set: &str, dot: bool, config: &std::path::Path) -> ExitCode {
    use pico_ipc_types::ring;
    use pico_supervisor::set::ProcessSet;
    let path = ProcessSet::find(set, config);
    let specs = match ProcessSet::load(&path)
        .map_err(|e| e.to_string())
        .and_then(|s| {
            s.ring()
                .map(|r| (s.name.clone(), r))
                .map_err(|e| format!("{}: {e}", path.display()))
        }) {
        Ok(s) => s,
        Err(e) => {
            error(&e);
            return ExitCode::from(2);
        }
    };
    let (name, specs) = specs;
    if dot {
        print!("{}", ring::dot(&name, &specs));
    } else {
        println!(
            "set {name} ({}): writer -> reader, service, how it is read",
            path.display()
        );
        print!("{}", ring::text(&specs));
        println!(
            "checked: one publisher per service, every input fed, backward edges where declared, sim/truth read by the base only"
        );
    }
    ExitCode::SUCCESS
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cause_is_said_once() {
        let io = std::io::Error::from(std::io::ErrorKind::NotFound);
        let said = io.to_string();
        let e = anyhow::Error::from(pico_harness::config::ConfigError::Read {
            path: "x.toml".into(),
            source: io,
        });
        let text = with_causes(&e);
        assert_eq!(text.matches(&said).count(), 1, "{text}");
        let e = anyhow::anyhow!("inner").context("outer");
        assert_eq!(with_causes(&e), "outer: inner");
    }
}
