//! The binaries' log set-up: plain text on stderr, colour only when stderr is a terminal.
//!
//! `auvms run` and systemd send the daemons' stderr to files and the journal; ANSI colour codes
//! there make the logs unreadable and un-greppable, so colour is decided by whether a person
//! is looking, not by default.

use std::io::IsTerminal;

/// Installs the global subscriber: level from `env_var` (a `tracing` filter such as `info` or
/// `auvms_daemon=debug`), `default_level` when it is unset or invalid.
pub fn init(env_var: &str, default_level: &str) {
    let filter = tracing_subscriber::EnvFilter::try_from_env(env_var)
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(default_level));
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .with_env_filter(filter)
        .init();
}
