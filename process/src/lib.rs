//! The one child-process helper of the workspace, used by `auvms run`, `auvms bench` and the
//! integration tests to start the real binaries.
//!
//! A [`ChildProcess`] is started with its stderr in a log file (stdin and stdout closed); it can
//! be waited on for a log line, for a condition or for its exit, each with a timeout; it is
//! stopped with SIGTERM and, after a grace period, SIGKILL — and stopped the same way when
//! dropped, so no error path leaves a process running. [`sibling_binary`] finds another binary
//! of the workspace next to the running executable.
//!
//! Nothing here panics. Every error names the binary and what happened, with the last line of
//! its log where there is one.
//!
//! ```no_run
//! use std::process::Command;
//! use std::time::Duration;
//!
//! use auvms_process::{sibling_binary, ChildProcess};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let controller = sibling_binary("auvms-controller")?;
//! let mut daemon = ChildProcess::spawn(
//!     Command::new(controller).args(["--runs", "1"]),
//!     "controller.log".as_ref(),
//! )?;
//! daemon.wait_for_log("serving realtime", Duration::from_secs(10))?;
//! let status = daemon.stop()?;
//! println!("{} ended: {status}", daemon.name());
//! # Ok(())
//! # }
//! ```

use std::io;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// How long [`ChildProcess::stop`] (and drop) waits after SIGTERM before it sends SIGKILL,
/// unless set with [`ChildProcess::with_stop_grace`]. The daemon and the plant write their
/// files and exit well within it.
pub const DEFAULT_STOP_GRACE: Duration = Duration::from_secs(5);

/// How often the waits look at the process and its log.
const POLL: Duration = Duration::from_millis(10);

/// Why [`sibling_binary`] found no binary.
#[derive(Debug, thiserror::Error)]
pub enum FindError {
    #[error("{name}: cannot locate the running executable: {source}")]
    NoCurrentExe { name: String, source: io::Error },
    #[error("{name} not found next to {exe} (build it: cargo build --release --workspace --bins)")]
    NotFound { name: String, exe: PathBuf },
}

/// Why [`ChildProcess::spawn`] started no process.
#[derive(Debug, thiserror::Error)]
pub enum SpawnError {
    #[error("{name}: cannot create its log {path}: {source}")]
    Log {
        name: String,
        path: PathBuf,
        source: io::Error,
    },
    #[error("{name}: cannot start {program}: {source}")]
    Start {
        name: String,
        program: PathBuf,
        source: io::Error,
    },
}

/// Why a wait of a [`ChildProcess`] ended without what it waited for.
#[derive(Debug, thiserror::Error)]
pub enum WaitError {
    /// The process ended first.
    #[error("{name} exited ({status}) while waiting for {what}: {last_line}")]
    Exited {
        name: String,
        what: String,
        status: ExitStatus,
        last_line: String,
    },
    /// The timeout passed; the process is still running.
    #[error("{name}: gave up waiting for {what} after {timeout:?}: {last_line}")]
    TimedOut {
        name: String,
        what: String,
        timeout: Duration,
        last_line: String,
    },
    /// Asking the kernel for the process's status failed.
    #[error("{name}: cannot wait for it: {source}")]
    Io { name: String, source: io::Error },
}

/// Why signalling or stopping a [`ChildProcess`] failed.
#[derive(Debug, thiserror::Error)]
#[error("{name}: cannot {action}: {source}")]
pub struct StopError {
    pub name: String,
    /// What failed: "send it signal 15", "reap it", ...
    pub action: String,
    pub source: io::Error,
}

/// The binary `name` in the folder of the running executable, or in the folder above it (test
/// and example executables live one level down, in `deps/` and `examples/`): cargo puts all of
/// a workspace's binaries in one target folder.
pub fn sibling_binary(name: &str) -> Result<PathBuf, FindError> {
    let exe = std::env::current_exe().map_err(|source| FindError::NoCurrentExe {
        name: name.into(),
        source,
    })?;
    let dir = exe.parent().unwrap_or(Path::new("."));
    std::iter::once(dir)
        .chain(dir.parent())
        .map(|d| d.join(name))
        .find(|p| p.is_file())
        .ok_or_else(|| FindError::NotFound {
            name: name.into(),
            exe,
        })
}

/// A running child process with its stderr in a log file; stopped (SIGTERM, then SIGKILL after
/// the grace period) and reaped when dropped.
#[derive(Debug)]
pub struct ChildProcess {
    /// The program's file name, for messages.
    name: String,
    log: PathBuf,
    child: Child,
    /// Set once the process has been reaped; from then on its pid is never signalled.
    status: Option<ExitStatus>,
    stop_grace: Duration,
}

impl ChildProcess {
    /// Starts `command` with stdin and stdout closed and stderr written to `log`, a new file
    /// (any stdio set on `command` is replaced). Its arguments and environment are the
    /// caller's: `ChildProcess::spawn(Command::new(path).args(args), log)`.
    pub fn spawn(command: &mut Command, log: &Path) -> Result<Self, SpawnError> {
        let program = PathBuf::from(command.get_program());
        let name = program.file_name().map_or_else(
            || program.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        let stderr = match std::fs::File::create(log) {
            Ok(file) => file,
            Err(source) => {
                return Err(SpawnError::Log {
                    name,
                    path: log.to_owned(),
                    source,
                })
            }
        };
        let child = match command
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(stderr)
            .spawn()
        {
            Ok(child) => child,
            Err(source) => {
                return Err(SpawnError::Start {
                    name,
                    program,
                    source,
                })
            }
        };
        Ok(Self {
            name,
            log: log.to_owned(),
            child,
            status: None,
            stop_grace: DEFAULT_STOP_GRACE,
        })
    }

    /// Sets how long [`stop`](Self::stop) waits between SIGTERM and SIGKILL
    /// (default [`DEFAULT_STOP_GRACE`]).
    #[must_use]
    pub fn with_stop_grace(mut self, grace: Duration) -> Self {
        self.stop_grace = grace;
        self
    }

    /// The program's file name (`auvms-controller`).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The process id.
    pub fn id(&self) -> u32 {
        self.child.id()
    }

    /// The file its stderr goes to.
    pub fn log_path(&self) -> &Path {
        &self.log
    }

    /// Everything it has logged so far (empty if the log cannot be read).
    pub fn log(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    /// The last non-empty line of its log, without terminal colour codes, for error messages.
    pub fn last_log_line(&self) -> String {
        last_line(&self.log())
    }

    /// Its exit status if it has ended (and reaps it), `None` while it runs.
    pub fn try_status(&mut self) -> Result<Option<ExitStatus>, WaitError> {
        self.poll().map_err(|source| WaitError::Io {
            name: self.name.clone(),
            source,
        })
    }

    /// Waits until `done()` holds, checking every 10 ms. Fails if the process exits first (a
    /// `done` that holds at its exit still counts) or after `timeout`; `what` names the awaited
    /// event in the error ("its telemetry port").
    pub fn wait_until(
        &mut self,
        what: &str,
        timeout: Duration,
        mut done: impl FnMut() -> bool,
    ) -> Result<(), WaitError> {
        let deadline = Instant::now() + timeout;
        loop {
            // The status first: what the process did before it exited is then seen by `done`.
            let exited = self.try_status()?;
            if done() {
                return Ok(());
            }
            if let Some(status) = exited {
                return Err(WaitError::Exited {
                    name: self.name.clone(),
                    what: what.into(),
                    status,
                    last_line: self.last_log_line(),
                });
            }
            if Instant::now() >= deadline {
                return Err(self.timed_out(what, timeout));
            }
            std::thread::sleep(POLL);
        }
    }

    /// Waits until its log contains `needle`.
    pub fn wait_for_log(&mut self, needle: &str, timeout: Duration) -> Result<(), WaitError> {
        let log = self.log.clone();
        let contains = || {
            std::fs::read_to_string(&log)
                .unwrap_or_default()
                .contains(needle)
        };
        self.wait_until(&format!("the log line {needle:?}"), timeout, contains)
    }

    /// Waits up to `timeout` for it to exit by itself. On a timeout it keeps running: stop it,
    /// or let drop do so.
    pub fn wait_exit(&mut self, timeout: Duration) -> Result<ExitStatus, WaitError> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(status) = self.try_status()? {
                return Ok(status);
            }
            if Instant::now() >= deadline {
                return Err(self.timed_out("its exit", timeout));
            }
            std::thread::sleep(POLL);
        }
    }

    /// Sends `signal` (`libc::SIGTERM`, `libc::SIGKILL`, ...); nothing if it has been reaped.
    pub fn signal(&mut self, signal: libc::c_int) -> Result<(), StopError> {
        if self.status.is_some() {
            return Ok(());
        }
        let stop_error = |source| StopError {
            name: self.name.clone(),
            action: format!("send it signal {signal}"),
            source,
        };
        let pid = libc::pid_t::try_from(self.child.id())
            .map_err(|_| stop_error(io::Error::other("pid out of range")))?;
        // SAFETY: kill(2) takes two integers and touches no memory of this process, so the call
        // is sound for any arguments. The pid is our own child's and it has not been reaped:
        // `status` is `None`, and `child` is private and only waited on through `poll` and
        // `kill`, which record the status. An unreaped child keeps its pid, so the signal
        // cannot reach an unrelated process, whatever the caller does.
        if unsafe { libc::kill(pid, signal) } == 0 {
            Ok(())
        } else {
            Err(stop_error(io::Error::last_os_error()))
        }
    }

    /// SIGTERM, up to the grace period for it to exit, then SIGKILL; reaps it and returns its
    /// exit status (at once if it has already ended).
    pub fn stop(&mut self) -> Result<ExitStatus, StopError> {
        if let Some(status) = self.poll().map_err(|e| self.reap_error(e))? {
            return Ok(status);
        }
        self.signal(libc::SIGTERM)?;
        let deadline = Instant::now() + self.stop_grace;
        loop {
            if let Some(status) = self.poll().map_err(|e| self.reap_error(e))? {
                return Ok(status);
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return self.kill();
            }
            std::thread::sleep(POLL.min(left));
        }
    }

    /// SIGKILL and reap; returns its exit status (at once if it has already ended).
    pub fn kill(&mut self) -> Result<ExitStatus, StopError> {
        if let Some(status) = self.status {
            return Ok(status);
        }
        self.signal(libc::SIGKILL)?;
        let status = self.child.wait().map_err(|e| self.reap_error(e))?;
        self.status = Some(status);
        Ok(status)
    }

    /// `try_wait` that records the status once the process is reaped.
    fn poll(&mut self) -> io::Result<Option<ExitStatus>> {
        if self.status.is_none() {
            self.status = self.child.try_wait()?;
        }
        Ok(self.status)
    }

    fn timed_out(&self, what: &str, timeout: Duration) -> WaitError {
        WaitError::TimedOut {
            name: self.name.clone(),
            what: what.into(),
            timeout,
            last_line: self.last_log_line(),
        }
    }

    fn reap_error(&self, source: io::Error) -> StopError {
        StopError {
            name: self.name.clone(),
            action: "reap it".into(),
            source,
        }
    }
}

impl Drop for ChildProcess {
    fn drop(&mut self) {
        // Nothing to report to from a drop; `stop` ends with SIGKILL whatever happens.
        let _ = self.stop();
    }
}

/// The last non-empty line of `text`, without ANSI escape sequences, or a note that there is
/// none.
fn last_line(text: &str) -> String {
    text.lines()
        .rev()
        .map(strip_ansi)
        .find(|l| !l.trim().is_empty())
        .unwrap_or_else(|| "(nothing logged)".into())
}

/// `text` without ANSI escape sequences (`ESC [ ... letter`).
fn strip_ansi(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut chars = text.chars();
    while let Some(c) = chars.next() {
        if c == '\u{1b}' {
            for d in chars.by_ref() {
                if d.is_ascii_alphabetic() {
                    break;
                }
            }
        } else {
            out.push(c);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::process::ExitStatusExt;

    /// Long enough for `sh` to start on a loaded machine.
    const STARTUP: Duration = Duration::from_secs(10);
    /// A grace period short enough to keep the tests quick.
    const SHORT_GRACE: Duration = Duration::from_millis(300);
    /// A shell loop that keeps the process alive; `sleep` in small steps so that a trapped
    /// signal is handled promptly.
    const IDLE: &str = "while :; do sleep 0.05; done";

    fn shell(script: &str, log: &Path) -> ChildProcess {
        ChildProcess::spawn(Command::new("/bin/sh").args(["-c", script]), log).unwrap()
    }

    fn is_alive(pid: u32) -> bool {
        Path::new(&format!("/proc/{pid}")).exists()
    }

    #[test]
    fn wait_for_log_returns_once_the_line_is_logged() {
        let dir = tempfile::tempdir().unwrap();
        let mut child = shell(
            "echo starting >&2; sleep 0.2; echo serving lockstep >&2; sleep 30",
            &dir.path().join("log"),
        );
        child.wait_for_log("serving lockstep", STARTUP).unwrap();
        assert!(child.log().contains("starting"));
        assert_eq!(child.last_log_line(), "serving lockstep");
    }

    #[test]
    fn a_line_logged_just_before_exit_still_counts() {
        let dir = tempfile::tempdir().unwrap();
        let mut child = shell("echo ready >&2", &dir.path().join("log"));
        child.wait_exit(STARTUP).unwrap();
        child.wait_for_log("ready", STARTUP).unwrap();
    }

    #[test]
    fn a_log_wait_that_times_out_names_the_binary_and_the_line() {
        let dir = tempfile::tempdir().unwrap();
        let mut child = ChildProcess::spawn(
            Command::new("sleep").arg("30"),
            &dir.path().join("sleep.log"),
        )
        .unwrap();
        let error = child
            .wait_for_log("serving", Duration::from_millis(100))
            .unwrap_err();
        assert!(matches!(error, WaitError::TimedOut { .. }), "{error:?}");
        let message = error.to_string();
        assert!(message.starts_with("sleep:"), "{message}");
        assert!(message.contains("\"serving\""), "{message}");
    }

    #[test]
    fn a_process_that_exits_before_the_line_is_reported_with_its_last_log_line() {
        let dir = tempfile::tempdir().unwrap();
        let mut child = shell(
            "echo '\x1b[31mERROR\x1b[0m bad gain' >&2; exit 2",
            &dir.path().join("log"),
        );
        let error = child.wait_for_log("serving", STARTUP).unwrap_err();
        let WaitError::Exited {
            status, last_line, ..
        } = &error
        else {
            panic!("{error:?}");
        };
        assert_eq!(status.code(), Some(2));
        assert_eq!(last_line, "ERROR bad gain");
        assert!(error.to_string().starts_with("sh exited"), "{error}");
    }

    #[test]
    fn wait_exit_returns_the_status_and_try_status_keeps_it() {
        let dir = tempfile::tempdir().unwrap();
        let mut child = shell("sleep 0.1; exit 7", &dir.path().join("log"));
        assert!(child.try_status().unwrap().is_none());
        assert_eq!(child.wait_exit(STARTUP).unwrap().code(), Some(7));
        assert_eq!(child.try_status().unwrap().and_then(|s| s.code()), Some(7));
    }

    #[test]
    fn an_exit_wait_that_times_out_names_the_binary_and_leaves_it_running() {
        let dir = tempfile::tempdir().unwrap();
        let mut child =
            ChildProcess::spawn(Command::new("sleep").arg("30"), &dir.path().join("log")).unwrap();
        let error = child.wait_exit(Duration::from_millis(100)).unwrap_err();
        assert!(
            error
                .to_string()
                .starts_with("sleep: gave up waiting for its exit"),
            "{error}"
        );
        assert!(child.try_status().unwrap().is_none());
    }

    #[test]
    fn stop_sends_sigterm_first() {
        let dir = tempfile::tempdir().unwrap();
        let mut child = shell(
            &format!("trap 'echo got TERM >&2; exit 3' TERM; echo trapped >&2; {IDLE}"),
            &dir.path().join("log"),
        );
        child.wait_for_log("trapped", STARTUP).unwrap();
        let status = child.stop().unwrap();
        assert_eq!(status.code(), Some(3));
        assert!(child.log().contains("got TERM"));
    }

    #[test]
    fn stop_escalates_to_sigkill_after_the_grace_period() {
        let dir = tempfile::tempdir().unwrap();
        let mut child = shell(
            &format!("trap '' TERM; echo ignoring TERM >&2; {IDLE}"),
            &dir.path().join("log"),
        )
        .with_stop_grace(SHORT_GRACE);
        child.wait_for_log("ignoring TERM", STARTUP).unwrap();
        let started = Instant::now();
        let status = child.stop().unwrap();
        assert_eq!(status.signal(), Some(libc::SIGKILL));
        assert!(started.elapsed() >= SHORT_GRACE, "{:?}", started.elapsed());
    }

    #[test]
    fn stop_of_an_ended_process_returns_its_status_and_signals_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let mut child = shell("exit 4", &dir.path().join("log"));
        child.wait_exit(STARTUP).unwrap();
        assert_eq!(child.stop().unwrap().code(), Some(4));
        assert_eq!(child.kill().unwrap().code(), Some(4));
        child.signal(libc::SIGTERM).unwrap();
    }

    #[test]
    fn drop_stops_the_process_with_sigterm() {
        let dir = tempfile::tempdir().unwrap();
        let log = dir.path().join("log");
        let mut child = shell(
            &format!("trap 'echo got TERM >&2; exit 0' TERM; echo trapped >&2; {IDLE}"),
            &log,
        );
        child.wait_for_log("trapped", STARTUP).unwrap();
        let pid = child.id();
        drop(child);
        assert!(!is_alive(pid));
        assert!(std::fs::read_to_string(&log).unwrap().contains("got TERM"));
    }

    #[test]
    fn drop_kills_a_process_that_ignores_sigterm() {
        let dir = tempfile::tempdir().unwrap();
        let mut child = shell(
            &format!("trap '' TERM; echo ignoring TERM >&2; {IDLE}"),
            &dir.path().join("log"),
        )
        .with_stop_grace(SHORT_GRACE);
        child.wait_for_log("ignoring TERM", STARTUP).unwrap();
        let pid = child.id();
        drop(child);
        assert!(!is_alive(pid));
    }

    #[test]
    fn a_program_that_does_not_exist_is_named_in_the_error() {
        let dir = tempfile::tempdir().unwrap();
        let error = ChildProcess::spawn(
            &mut Command::new("/nonexistent/auvms-plant"),
            &dir.path().join("log"),
        )
        .unwrap_err();
        assert!(matches!(error, SpawnError::Start { .. }), "{error:?}");
        assert!(error.to_string().starts_with("auvms-plant:"), "{error}");
    }

    #[test]
    fn a_log_that_cannot_be_created_is_named_in_the_error() {
        let error = ChildProcess::spawn(
            &mut Command::new("sleep"),
            Path::new("/nonexistent/dir/sleep.log"),
        )
        .unwrap_err();
        assert!(matches!(error, SpawnError::Log { .. }), "{error:?}");
        assert!(
            error.to_string().contains("/nonexistent/dir/sleep.log"),
            "{error}"
        );
    }

    #[test]
    fn a_missing_sibling_binary_is_named_in_the_error() {
        let error = sibling_binary("auvms-no-such-binary").unwrap_err();
        assert!(matches!(error, FindError::NotFound { .. }), "{error:?}");
        assert!(error
            .to_string()
            .starts_with("auvms-no-such-binary not found next to"));
    }

    #[test]
    fn an_empty_log_says_so() {
        assert_eq!(last_line(""), "(nothing logged)");
        assert_eq!(last_line("first\n\x1b[2m  \x1b[0m\n"), "first");
    }
}
