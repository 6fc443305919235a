//! Fault injection for campaigns (`pico run --chaos SPEC`): at fixed sim-time
//! intervals the supervisor kills a random worker (SIGKILL), hangs one
//! (SIGSTOP, so the heartbeat watch must catch it), hot-swaps the
//! localiser, or kills the base (which restarts the whole set). Times are
//! the sim time of the whole run, across restarts of the base. Choices come from a generator seeded by the run's seed, so a
//! lockstep run with chaos is repeatable in what it does and when.

use crate::set::WorkerSpec;
use crate::swap::{PoseView, Swapping, start_swap};
use crate::workers::{Worker, send};
use pico_ipc_types::LocaliserVariant;
use std::path::PathBuf;
use std::process::Command;
use std::time::Instant;

/// What a chaos action does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChaosKind {
    /// SIGKILL a random worker other than the base.
    Kill,
    /// SIGSTOP a random worker other than the base.
    Hang,
    /// Hot-swap the localiser (alternating variants).
    Swap,
    /// SIGKILL the base, which restarts the whole set.
    KillBase,
}

impl ChaosKind {
    /// Every kind.
    pub const ALL: [Self; 4] = [Self::Kill, Self::Hang, Self::Swap, Self::KillBase];

    /// Its name in a `--chaos` spec and in the report.
    pub fn word(self) -> &'static str {
        match self {
            Self::Kill => "kill",
            Self::Hang => "hang",
            Self::Swap => "swap",
            Self::KillBase => "kill-base",
        }
    }
}

/// One kind of fault and how often, in sim seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChaosRule {
    /// The fault.
    pub kind: ChaosKind,
    /// Its period, sim seconds (infinite for a fault done once, `at=`).
    pub every_s: f64,
}

/// A chaos schedule: `kill:every=20s,hang:every=45s,swap:every=30s`; a
/// fault done once is `kill-base:at=12s`.
#[derive(Debug, Clone, PartialEq)]
pub struct Chaos {
    rules: Vec<(ChaosRule, f64)>,
    state: u64,
}

impl Chaos {
    /// Parses a spec; the error says what was expected.
    pub fn parse(spec: &str, seed: u64) -> Result<Self, String> {
        let mut rules = Vec::new();
        for part in spec.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let (kind, opts) = part.split_once(':').unwrap_or((part, ""));
            let Some(kind) = ChaosKind::ALL.into_iter().find(|k| k.word() == kind) else {
                return Err(format!(
                    "--chaos: unknown fault `{kind}`: expected kill, hang, swap or kill-base"
                ));
            };
            let (once, every) = match (opts.strip_prefix("every="), opts.strip_prefix("at=")) {
                (Some(every), _) => (false, every),
                (None, Some(at)) => (true, at),
                (None, None) => {
                    return Err(format!(
                        "--chaos: `{part}`: expected {kind_s}:every=<seconds>s or {kind_s}:at=<seconds>s",
                        kind_s = part.split(':').next().unwrap_or("kill")
                    ));
                }
            };
            let secs: f64 = every
                .trim_end_matches('s')
                .parse()
                .map_err(|e| format!("--chaos: `{every}`: {e}; expected seconds, e.g. 20s"))?;
            if !(secs.is_finite() && (1.0..=86_400.0).contains(&secs)) {
                return Err(format!("--chaos: `{every}`: expected 1 to 86400 s"));
            }
            rules.push((
                ChaosRule {
                    kind,
                    every_s: if once { f64::INFINITY } else { secs },
                },
                secs,
            ));
        }
        if rules.is_empty() {
            return Err("--chaos: expected at least one fault, e.g. kill:every=20s".into());
        }
        Ok(Self {
            rules,
            state: seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1,
        })
    }

    /// The faults due at sim time `t_s` (each rule at most once per call).
    pub fn due(&mut self, t_s: f64) -> Vec<ChaosKind> {
        let mut out = Vec::new();
        for (rule, next) in &mut self.rules {
            if t_s >= *next {
                out.push(rule.kind);
                *next += rule.every_s;
            }
        }
        out
    }

    /// A number in `0..n` from the schedule's generator (xorshift64*).
    pub fn pick(&mut self, n: usize) -> usize {
        let mut x = self.state;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.state = x;
        (x.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 33) as usize % n.max(1)
    }
}

/// What one chaos action did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Injected {
    /// The worker it hit, if any.
    pub worker: Option<String>,
    /// What was done.
    pub text: String,
    /// A swap that could not start: the variant asked for, and why.
    pub swap_refused: Option<(String, String)>,
}

impl Injected {
    fn hit(worker: &str, text: String) -> Self {
        Self {
            worker: Some(worker.to_owned()),
            text,
            swap_refused: None,
        }
    }

    fn nothing(text: &str) -> Self {
        Self {
            worker: None,
            text: text.to_owned(),
            swap_refused: None,
        }
    }
}

/// Carries out one chaos action; returns what was done.
pub(crate) fn inject<R>(
    kind: ChaosKind,
    workers: &mut [Worker],
    chaos: Option<&mut Chaos>,
    view: &PoseView,
    swapping: &mut Option<Swapping<R>>,
    now: Instant,
    command: &dyn Fn(&WorkerSpec, &PathBuf, &[String]) -> Command,
) -> Injected {
    let Some(chaos) = chaos else {
        return Injected::nothing("");
    };
    match kind {
        ChaosKind::Kill | ChaosKind::Hang => {
            let alive: Vec<usize> = (0..workers.len())
                .filter(|&i| {
                    !workers[i].spec.base && !workers[i].spec.observer && workers[i].pid().is_some()
                })
                .collect();
            if alive.is_empty() {
                return Injected::nothing("nothing to hit");
            }
            let w = &mut workers[alive[chaos.pick(alive.len())]];
            let Some(pid) = w.pid() else {
                return Injected::nothing("nothing to hit");
            };
            w.injected = true;
            if kind == ChaosKind::Kill {
                send(libc::SIGKILL, pid);
                Injected::hit(
                    &w.spec.name,
                    format!("killed `{}` (pid {pid})", w.spec.name),
                )
            } else {
                send(libc::SIGSTOP, pid);
                Injected::hit(
                    &w.spec.name,
                    format!("hung `{}` (pid {pid}, SIGSTOP)", w.spec.name),
                )
            }
        }
        ChaosKind::KillBase => match workers.iter_mut().find(|w| w.spec.base) {
            Some(w) => match w.pid() {
                Some(pid) => {
                    w.injected = true;
                    send(libc::SIGKILL, pid);
                    Injected::hit(
                        &w.spec.name,
                        format!("killed the base `{}` (pid {pid})", w.spec.name),
                    )
                }
                None => Injected::nothing("the base is not running"),
            },
            None => Injected::nothing("the set has no base"),
        },
        ChaosKind::Swap => {
            if swapping.is_some() {
                return Injected::nothing("swap skipped: one is under way");
            }
            // To the other map localiser.
            let to = match view
                .latest
                .and_then(|p| LocaliserVariant::from_id(p.localiser_id))
            {
                Some(LocaliserVariant::Particles) => LocaliserVariant::Corners,
                _ => LocaliserVariant::Particles,
            }
            .word();
            match start_swap(workers, view, to, now, command) {
                Ok(sw) => {
                    *swapping = Some(sw);
                    Injected::nothing(&format!("swapping the localiser to {to}"))
                }
                Err(e) => Injected {
                    worker: None,
                    text: format!("swap to {to} refused: {e}"),
                    swap_refused: Some((to.to_owned(), e)),
                },
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_spec_parses_and_fires_on_schedule() {
        let mut c = Chaos::parse("kill:every=20s,swap:every=30s", 7).unwrap();
        assert!(c.due(19.9).is_empty());
        assert_eq!(c.due(20.0), vec![ChaosKind::Kill]);
        assert_eq!(c.due(30.0), vec![ChaosKind::Swap]);
        assert_eq!(c.due(40.0), vec![ChaosKind::Kill]);
        let picks: Vec<usize> = (0..100).map(|_| c.pick(6)).collect();
        assert!(picks.iter().all(|&p| p < 6));
        assert!((0..6).all(|k| picks.contains(&k)), "{picks:?}");
        // Repeatable from the seed.
        let mut a = Chaos::parse("kill:every=5s", 3).unwrap();
        let mut b = Chaos::parse("kill:every=5s", 3).unwrap();
        assert_eq!((a.pick(10), a.pick(10)), (b.pick(10), b.pick(10)));
    }

    #[test]
    fn a_fault_at_a_time_happens_once() {
        let mut c = Chaos::parse("kill-base:at=12s", 1).unwrap();
        assert!(c.due(11.0).is_empty());
        assert_eq!(c.due(12.5), vec![ChaosKind::KillBase]);
        assert!(c.due(1e9).is_empty());
    }

    #[test]
    fn bad_specs_say_what_was_expected() {
        for (spec, want) in [
            ("explode:every=3s", "unknown fault"),
            ("kill", "every="),
            ("kill:every=xs", "expected seconds"),
            ("kill:every=0.5s", "1 to 86400 s"),
            ("kill:every=1e308s", "1 to 86400 s"),
            ("kill-base:at=NaNs", "1 to 86400 s"),
            ("", "at least one fault"),
        ] {
            let e = Chaos::parse(spec, 1).unwrap_err();
            assert!(e.contains(want), "{spec}: {e}");
        }
    }
}
