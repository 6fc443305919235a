//! The `pico` command and its supervisor.
//!
//! The supervisor makes a process set one robot: it starts the workers of a set
//! together inside their instance, the base once every other worker has sent
//! its first heartbeat, then watches. A crash is seen at once (it is the
//! parent; SIGCHLD wakes it) and answered with a restart after an exponential
//! backoff; more than N restarts in T seconds (Erlang/OTP's restart intensity)
//! stops the set. A heartbeat older than its deadline means the worker hangs:
//! it is killed and restarted. The no-stall rule is watched in sim time from
//! the base's odometry: an alert at the warning threshold, then escalation
//! (restart a worker whose outputs went stale; drive, by the same rule on the
//! same odometry, performs a recovery motion). One [`supervise`] call runs one
//! set; the supervisor's concerns are methods of one type, one each. `pico
//! status`, `pico stop` and `pico restart` reach the running supervisor over an
//! iceoryx2 request-response service of its instance.

/// `println!` that ignores a closed stdout (`pico run … | head` ends
/// quietly, the run unharmed, instead of panicking on a broken pipe).
#[macro_export]
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout().lock(), $($t)*);
    }};
}

/// `print!` that ignores a closed stdout (see [`say!`]).
#[macro_export]
macro_rules! say_raw {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let mut out = std::io::stdout().lock();
        let _ = write!(out, $($t)*);
        let _ = out.flush();
    }};
}

pub mod about;
pub mod campaign;
pub mod chaos;
pub mod client;
pub mod launch;
pub mod policy;
pub mod print;
pub mod run;
pub mod set;
pub mod supervise;
mod supervisor;
pub mod swap;
mod workers;
