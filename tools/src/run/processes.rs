//! The real `auvms-plant` and `auvms-controller` processes of a run: found next to the `auvms`
//! executable, started with arguments, stopped with SIGTERM (so the daemon writes its timing
//! files) and reaped, also when the run fails half-way.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use super::RunError;

/// The plant simulator binary.
pub const PLANT_BIN: &str = "auvms-plant";
/// The controller daemon binary.
pub const CONTROLLER_BIN: &str = "auvms-controller";

/// How long a process gets to exit after SIGTERM before it is killed.
const TERM_GRACE: Duration = Duration::from_secs(5);

/// `name` in the folder of the running executable (cargo puts all of a workspace's binaries in
/// one target folder).
pub fn sibling_binary(name: &str) -> Result<PathBuf, RunError> {
    let exe = std::env::current_exe().map_err(|e| RunError::Binary {
        name: name.into(),
        reason: format!("cannot locate the running executable: {e}"),
    })?;
    let dir = exe.parent().unwrap_or(Path::new("."));
    // Test binaries live one level down, in `deps/`.
    let candidates = [dir.join(name), dir.join("..").join(name)];
    candidates
        .iter()
        .find(|p| p.is_file())
        .cloned()
        .ok_or_else(|| RunError::Binary {
            name: name.into(),
            reason: format!(
                "not found next to {} (build it: cargo build --release --workspace --bins)",
                exe.display()
            ),
        })
}

/// Under `cargo run` (the README's command), builds the plant and controller binaries next to
/// `auvms` when they are missing: `cargo run -p auvms-tools` builds only this package's binary.
/// Off when `AUVMS_NO_BUILD` is set (the tests, which must not wait on cargo's lock).
pub fn build_missing_binaries() -> Result<(), RunError> {
    let missing = [PLANT_BIN, CONTROLLER_BIN]
        .iter()
        .any(|name| sibling_binary(name).is_err());
    let (Some(cargo), Some(manifest_dir)) = (
        std::env::var_os("CARGO"),
        std::env::var_os("CARGO_MANIFEST_DIR"),
    ) else {
        return Ok(());
    };
    if !missing || std::env::var_os("AUVMS_NO_BUILD").is_some() {
        return Ok(());
    }
    let release = std::env::current_exe()
        .ok()
        .and_then(|exe| exe.parent().map(|d| d.ends_with("release")))
        .unwrap_or(false);
    let workspace = Path::new(&manifest_dir).join("..").join("Cargo.toml");
    eprintln!("auvms: building {PLANT_BIN} and {CONTROLLER_BIN} (first run)");
    let mut command = Command::new(cargo);
    command.args([
        "build",
        "-p",
        "plant-sim",
        "-p",
        "auvms-daemon",
        "--bins",
        "--manifest-path",
    ]);
    command.arg(&workspace);
    if release {
        command.arg("--release");
    }
    let status = command.status().map_err(|e| RunError::Binary {
        name: "cargo".into(),
        reason: format!("cannot build the plant and controller binaries: {e}"),
    })?;
    if !status.success() {
        return Err(RunError::Binary {
            name: "cargo".into(),
            reason: format!("building the plant and controller binaries failed ({status})"),
        });
    }
    Ok(())
}

/// A child process that is terminated and reaped when dropped.
pub struct Managed {
    name: String,
    child: Option<Child>,
}

impl Managed {
    /// Starts `binary` with `args`; its stderr goes to `log` (one file per process in the
    /// output folder), its stdout is discarded.
    pub fn spawn(binary: &Path, args: &[String], log: &Path) -> Result<Self, RunError> {
        let name = binary.file_name().map_or_else(
            || binary.display().to_string(),
            |n| n.to_string_lossy().into(),
        );
        let stderr = std::fs::File::create(log).map_err(|e| RunError::Io {
            path: log.to_owned(),
            source: e,
        })?;
        let child = Command::new(binary)
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(stderr)
            .spawn()
            .map_err(|e| RunError::Binary {
                name: name.clone(),
                reason: format!("cannot start {}: {e}", binary.display()),
            })?;
        Ok(Self {
            name,
            child: Some(child),
        })
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// The exit status if the process has ended.
    pub fn try_status(&mut self) -> Option<ExitStatus> {
        self.child.as_mut()?.try_wait().ok().flatten()
    }

    /// Waits up to `timeout` for the process to exit by itself.
    pub fn wait_for(&mut self, timeout: Duration) -> Option<ExitStatus> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(status) = self.try_status() {
                return Some(status);
            }
            if Instant::now() >= deadline {
                return None;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// Sends SIGTERM, waits up to the grace period, then kills; returns the exit status.
    pub fn terminate(&mut self) -> Option<ExitStatus> {
        let mut child = self.child.take()?;
        if let Ok(Some(status)) = child.try_wait() {
            return Some(status);
        }
        if let Ok(pid) = i32::try_from(child.id()) {
            // SAFETY: plain syscall on our own child's pid, which has not been reaped yet.
            unsafe {
                libc::kill(pid, libc::SIGTERM);
            }
        }
        let deadline = Instant::now() + TERM_GRACE;
        while Instant::now() < deadline {
            if let Ok(Some(status)) = child.try_wait() {
                return Some(status);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = child.kill();
        child.wait().ok()
    }
}

impl Drop for Managed {
    fn drop(&mut self) {
        self.terminate();
    }
}

/// The last non-empty line of a process's log, without terminal colour codes, for error
/// messages.
pub fn last_log_line(log: &Path) -> String {
    let text = std::fs::read_to_string(log).unwrap_or_default();
    let line = text
        .lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .unwrap_or_default();
    strip_ansi(line)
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
