//! Stop requests: SIGINT, SIGTERM and the death of the supervising parent.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Set when the process has been asked to stop.
///
/// The handlers only set a flag (async-signal-safe). A blocked wait returns at
/// once because the signal interrupts its `epoll`/`select` with `EINTR`, which
/// iceoryx2 reports as an interrupt; iceoryx2's own handler is disabled, so it
/// cannot swallow SIGTERM.
#[derive(Debug, Clone)]
pub struct StopSignal {
    flag: Arc<AtomicBool>,
    parent: Option<u32>,
}

impl StopSignal {
    /// Installs SIGINT/SIGTERM handlers. With `parent`, the process also stops
    /// when that parent dies: the kernel sends SIGTERM (`PR_SET_PDEATHSIG`), and
    /// [`StopSignal::requested`] checks the parent PID as a fallback.
    pub fn install(parent: Option<u32>) -> std::io::Result<Self> {
        let flag = Arc::new(AtomicBool::new(false));
        for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            signal_hook::flag::register(signal, Arc::clone(&flag))?;
        }
        if parent.is_some() {
            // SAFETY: prctl(PR_SET_PDEATHSIG) takes plain integers and affects only
            // this process.
            let rc = unsafe { libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) };
            if rc != 0 {
                return Err(std::io::Error::last_os_error());
            }
        }
        Ok(Self { flag, parent })
    }

    /// Whether a stop was requested (a signal, or the parent is gone).
    pub fn requested(&self) -> bool {
        self.flag.load(Ordering::Relaxed) || self.parent_gone()
    }

    /// Whether a signal or [`StopSignal::request`] asked for a stop (the
    /// flag alone, without a system call: for a loop that polls often; the
    /// kernel's SIGTERM on the parent's death sets it too).
    pub fn flagged(&self) -> bool {
        self.flag.load(Ordering::Relaxed)
    }

    /// Whether the supervising parent has died (we were re-parented).
    pub fn parent_gone(&self) -> bool {
        match self.parent {
            // SAFETY: getppid has no preconditions.
            Some(pid) => (unsafe { libc::getppid() }) as u32 != pid,
            None => false,
        }
    }

    /// Requests a stop from inside the process.
    pub fn request(&self) {
        self.flag.store(true, Ordering::Relaxed);
    }
}
