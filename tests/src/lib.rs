//! Helpers shared by the integration tests in `tests/tests/`: finding and starting the real
//! binaries (killed when the test ends, passing or not), per-test service prefixes and
//! folders, and a telemetry recorder.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use auvms_ipc::ObserverPorts;
use ipc_types::{ControlCommand, PlantState, ServiceNames, Telemetry};

/// The folder of the workspace's binaries: the test executable lives in `target/<profile>/deps`.
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("the test executable has a path");
    let deps = exe.parent().expect("the test executable is in a folder");
    deps.parent().unwrap_or(deps).to_path_buf()
}

/// Path of the workspace binary `name`, with a clear failure if it was not built.
pub fn binary(name: &str) -> PathBuf {
    let path = bin_dir().join(name);
    assert!(
        path.exists(),
        "{} not found: build the workspace first (cargo test --workspace --release builds it)",
        path.display()
    );
    path
}

/// A service prefix no other test (or test run) uses.
pub fn unique_prefix(test: &str) -> String {
    format!("test-{test}-{}", std::process::id())
}

/// A scratch folder, removed when dropped.
pub struct ScratchDir(PathBuf);

impl ScratchDir {
    pub fn new(test: &str) -> Self {
        let path = std::env::temp_dir().join(format!("auvms-{test}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&path);
        std::fs::create_dir_all(&path).expect("temp dir is writable");
        Self(path)
    }

    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for ScratchDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A child process killed when dropped, so a failing test leaves nothing running. Its stderr
/// goes to a file for the test to read.
pub struct ChildGuard {
    child: Option<Child>,
    stderr_path: PathBuf,
}

impl ChildGuard {
    /// Starts `program args` with stderr captured to `stderr_path`.
    pub fn spawn(program: &Path, args: &[&str], stderr_path: &Path) -> Self {
        Self::spawn_with_env(program, args, &[], stderr_path)
    }

    /// Same, with extra environment variables.
    pub fn spawn_with_env(
        program: &Path,
        args: &[&str],
        env: &[(&str, &str)],
        stderr_path: &Path,
    ) -> Self {
        let stderr = std::fs::File::create(stderr_path).expect("log file is writable");
        let child = Command::new(program)
            .args(args)
            .envs(env.iter().copied())
            .stdout(Stdio::null())
            .stderr(stderr)
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {}: {e}", program.display()));
        Self {
            child: Some(child),
            stderr_path: stderr_path.to_owned(),
        }
    }

    pub fn stderr(&self) -> String {
        std::fs::read_to_string(&self.stderr_path).unwrap_or_default()
    }

    /// Waits until stderr contains `needle`; panics with the log after `timeout`.
    pub fn wait_for_log(&mut self, needle: &str, timeout: Duration) {
        let start = Instant::now();
        while start.elapsed() < timeout {
            if self.stderr().contains(needle) {
                return;
            }
            if let Some(status) = self.try_status() {
                panic!(
                    "process exited ({status}) before logging {needle:?}:\n{}",
                    self.stderr()
                );
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        panic!("no {needle:?} within {timeout:?}:\n{}", self.stderr());
    }

    /// Sends `signal` (`libc::SIGKILL`, `libc::SIGTERM`, ...) to the process.
    pub fn signal(&mut self, signal: libc::c_int) {
        if let Some(child) = &self.child {
            // SAFETY: kill(2) on our own child's pid; it has not been reaped yet.
            unsafe { libc::kill(child.id() as libc::pid_t, signal) };
        }
    }

    /// SIGKILL, and reap it: nothing of it is left but what it left in shared memory.
    pub fn kill_hard(&mut self) {
        self.signal(libc::SIGKILL);
        if let Some(child) = self.child.as_mut() {
            let _ = child.wait();
        }
    }

    /// Whether the process is still running.
    pub fn is_running(&mut self) -> bool {
        self.child.is_some() && self.try_status().is_none()
    }

    pub fn try_status(&mut self) -> Option<ExitStatus> {
        self.child
            .as_mut()
            .and_then(|c| c.try_wait().ok().flatten())
    }

    /// Waits for the process to exit; kills it and panics with its log after `timeout`.
    pub fn wait_exit(&mut self, timeout: Duration) -> ExitStatus {
        let start = Instant::now();
        while start.elapsed() < timeout {
            if let Some(status) = self.try_status() {
                return status;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        self.kill();
        panic!("still running after {timeout:?}:\n{}", self.stderr());
    }

    fn kill(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        self.kill();
    }
}

/// Subscribes to a deployment's telemetry and keeps every sample.
pub struct TelemetryRecorder {
    ports: ObserverPorts,
    pub samples: Vec<Telemetry>,
}

impl TelemetryRecorder {
    pub fn new(prefix: &str) -> Self {
        let names = ServiceNames::new(prefix).expect("test prefixes are valid");
        Self {
            ports: ObserverPorts::open(&names, "auvms-test-recorder").expect("observer ports"),
            samples: Vec::new(),
        }
    }

    /// Takes everything waiting.
    pub fn drain(&mut self) {
        let samples = &mut self.samples;
        let _ = self.ports.drain_telemetry(|t| samples.push(*t));
    }

    /// Drains until `done` holds for the samples so far, or `timeout`.
    pub fn record_until(&mut self, timeout: Duration, mut done: impl FnMut(&[Telemetry]) -> bool) {
        let start = Instant::now();
        while start.elapsed() < timeout && !done(&self.samples) {
            self.drain();
            std::thread::sleep(Duration::from_micros(200));
        }
        self.drain();
    }
}

/// Watches a deployment's latest-value services (state and command) the way a peer sees them:
/// polling returns the newest message, if a new one came.
pub struct PeerWatcher {
    ports: ObserverPorts,
}

impl PeerWatcher {
    pub fn new(prefix: &str) -> Self {
        let names = ServiceNames::new(prefix).expect("test prefixes are valid");
        Self {
            ports: ObserverPorts::open(&names, "auvms-test-watcher").expect("observer ports"),
        }
    }

    pub fn state(&self) -> Option<PlantState> {
        self.ports.latest_state().ok().flatten()
    }

    pub fn command(&self) -> Option<ControlCommand> {
        self.ports.latest_command().ok().flatten()
    }
}

/// Reads `timing.json` of a run folder.
pub fn read_timing_json(run_dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(run_dir.join("timing.json"))
        .unwrap_or_else(|e| panic!("{}: {e}", run_dir.display()));
    serde_json::from_str(&text).expect("timing.json is JSON")
}

/// The total count of all intervals of an `.hlog` file, decoded with the hdrhistogram crate.
pub fn hlog_total_count(path: &Path) -> u64 {
    use base64::Engine as _;
    use hdrhistogram::serialization::interval_log::{IntervalLogIterator, LogEntry};
    use hdrhistogram::serialization::Deserializer;

    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut deserializer = Deserializer::new();
    let mut total = 0;
    for entry in IntervalLogIterator::new(&bytes) {
        if let LogEntry::Interval(interval) = entry.expect("well-formed interval log") {
            let encoded = base64::engine::general_purpose::STANDARD
                .decode(interval.encoded_histogram())
                .expect("base64 histogram");
            let histogram: hdrhistogram::Histogram<u64> = deserializer
                .deserialize(&mut encoded.as_slice())
                .expect("V2 histogram");
            total += histogram.len();
        }
    }
    total
}
