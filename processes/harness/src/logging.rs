//! Logs through `tracing`, for pico and for iceoryx2.

use std::sync::Once;

/// Installs the `tracing` subscriber for a process: human-readable lines on
/// stderr, filtered by `PICO_LOG` (or `RUST_LOG`), default `info`.
pub fn init() {
    init_quieting(&[]);
}

/// [`init`], with each of `quiet`'s `(target, level)` (a library's
/// chatter, e.g. `("rustdds", "error")`) added to the filter unless the
/// filter the user gave names that target.
pub fn init_quieting(quiet: &[(&str, &str)]) {
    let mut filter = std::env::var("PICO_LOG")
        .or_else(|_| std::env::var("RUST_LOG"))
        .unwrap_or_else(|_| "info".to_owned());
    for (target, level) in quiet {
        if !filter.contains(target) {
            filter.push_str(&format!(",{target}={level}"));
        }
    }
    let _ = tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::new(filter))
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_target(false)
        .try_init();
}

/// Sets iceoryx2's own log level once per process.
///
/// iceoryx2 logs through `tracing` (its `tracing` feature) but filters first by
/// its own level. Every node is built with an explicit per-instance config, so
/// the "no config file was loaded" warning never arises; the default level is
/// `Error` so that routine events (such as cleaning up after a dead node) do not
/// reach users. `IOX2_LOG_LEVEL` overrides it for debugging.
pub fn quiet_iceoryx2() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    });
}
