//! A terminal's Ctrl-Z (SIGTSTP) on the supervisor: the whole set stops
//! with it, and `fg` (SIGCONT) resumes it. The workers have process groups
//! of their own, so the terminal stops only the supervisor; left alone,
//! the workers would run on unsupervised. On a robot set the bridge is left
//! running: with drive stopped it holds the robot at zero velocity.

use super::Supervisor;
use crate::workers::send;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Set by SIGTSTP.
#[derive(Debug, Clone)]
pub(crate) struct SuspendRequest(Arc<AtomicBool>);

impl SuspendRequest {
    /// Takes SIGTSTP from its default (stop this process alone).
    pub(crate) fn install() -> std::io::Result<Self> {
        let flag = Arc::new(AtomicBool::new(false));
        signal_hook::flag::register(signal_hook::consts::SIGTSTP, Arc::clone(&flag))?;
        Ok(Self(flag))
    }

    fn take(&self) -> bool {
        self.0.swap(false, Ordering::Relaxed)
    }
}

impl Supervisor<'_> {
    /// On SIGTSTP: stops the workers, then this process; once continued,
    /// continues them and gives every watch a fresh start (the stop was
    /// asked for, not a hang or a standstill).
    pub(super) fn suspend_if_asked(&mut self) {
        if !self.suspend.as_ref().is_some_and(SuspendRequest::take) {
            return;
        }
        let robot = self.launch.set.robot;
        let stopped: Vec<u32> = self
            .workers
            .iter()
            .filter(|w| !(robot && w.spec.base))
            .filter_map(|w| w.pid())
            .collect();
        for &pid in &stopped {
            send(libc::SIGSTOP, pid);
        }
        let text = if robot {
            "Ctrl-Z: the set is stopped, but for the bridge, which holds the robot at zero velocity; `fg` resumes it"
        } else {
            "Ctrl-Z: the set is stopped; `fg` resumes it"
        };
        tracing::warn!("{text}");
        // SAFETY: raise(3) with a valid signal; this process stops here
        // until a SIGCONT.
        unsafe {
            libc::raise(libc::SIGSTOP);
        }
        for &pid in &stopped {
            send(libc::SIGCONT, pid);
        }
        #[allow(clippy::disallowed_methods)] // the supervisor's wall clock
        let now = Instant::now();
        for w in &mut self.workers {
            w.beat = None;
            w.started = now;
        }
        self.silence.restart(now);
        self.watch = crate::policy::StandstillWatch::new(
            self.sup.standstill_warn_s,
            self.sup.standstill_escalate_s,
        );
        tracing::info!("the set resumes");
    }
}
