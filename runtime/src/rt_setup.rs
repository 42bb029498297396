//! Real-time set-up of the calling thread: SCHED_FIFO, CPU pinning, locked memory, the CPU held
//! out of deep idle states, and a 1 ns timer slack.
//!
//! Each step is best-effort (a failure is logged as a warning and the loop runs anyway, with
//! worse timing) unless the caller asks for all of them to be mandatory (`--require-rt`).
//! The returned [`RtGuard`] must live as long as the loop: it holds `/dev/cpu_dma_latency` open,
//! and the kernel drops the latency request when the file is closed.

use std::fs::File;
use std::io::Write;

use serde::{Deserialize, Serialize};
use thread_priority::{
    RealtimeThreadSchedulePolicy, ThreadPriority, ThreadPriorityValue, ThreadSchedulePolicy,
};

/// RT settings of a config file's `[rt]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RtConfig {
    /// SCHED_FIFO priority of the loop thread, 1..=99; 0 leaves the normal scheduler.
    #[serde(default = "default_priority")]
    pub fifo_priority: u8,
    /// CPU to pin the loop thread to: a CPU id as the kernel numbers them (`/proc/cpuinfo`,
    /// `taskset`, systemd's `CPUAffinity=`), which must be in the process's allowed set; none
    /// leaves the thread on the process's CPUs.
    #[serde(default)]
    pub cpu: Option<usize>,
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)`: no page fault on the loop's path.
    #[serde(default = "yes")]
    pub lock_memory: bool,
    /// Hold `/dev/cpu_dma_latency` at 0 while the loop runs, so that an idle CPU does not
    /// enter a deep C-state (on this kind of VM, a halted vCPU costs tens of us to wake).
    #[serde(default = "yes")]
    pub hold_cpu_dma_latency: bool,
    /// Whether `--require-rt` covers the `/dev/cpu_dma_latency` hold. The device is
    /// `root:root 0600` unless a udev rule opens it (`deploy/udev/`); on a host without that
    /// rule, `false` lets a required set-up go on with a warning instead of refusing to start.
    /// Without `--require-rt` a failed hold is a warning either way.
    #[serde(default = "yes")]
    pub require_cpu_dma_latency: bool,
    /// `PR_SET_TIMERSLACK` in ns; the default 50 us slack would blur every wake-up.
    #[serde(default = "default_timer_slack_ns")]
    pub timer_slack_ns: u64,
}

fn default_priority() -> u8 {
    80
}

fn yes() -> bool {
    true
}

fn default_timer_slack_ns() -> u64 {
    1
}

impl Default for RtConfig {
    fn default() -> Self {
        Self {
            fifo_priority: default_priority(),
            cpu: None,
            lock_memory: true,
            hold_cpu_dma_latency: true,
            require_cpu_dma_latency: true,
            timer_slack_ns: default_timer_slack_ns(),
        }
    }
}

impl RtConfig {
    /// Checks the ranges; `key_prefix` is the table's name in the config file (`rt`).
    pub fn validate(&self, key_prefix: &str) -> Result<(), auvms_config::ConfigError> {
        if self.fifo_priority > 99 {
            return Err(auvms_config::ConfigError::invalid(
                format!("{key_prefix}.fifo_priority"),
                self.fifo_priority,
                "allowed: 0 (normal scheduling) or a SCHED_FIFO priority 1..=99",
            ));
        }
        if self.timer_slack_ns == 0 {
            return Err(auvms_config::ConfigError::invalid(
                format!("{key_prefix}.timer_slack_ns"),
                self.timer_slack_ns,
                "allowed: at least 1 (0 would restore the default slack of 50 us)",
            ));
        }
        Ok(())
    }
}

/// One RT step that could not be done.
#[derive(Debug, thiserror::Error)]
pub enum RtSetupError {
    #[error("SCHED_FIFO priority {priority}: {reason} (needs root or CAP_SYS_NICE / LimitRTPRIO)")]
    Scheduler { priority: u8, reason: String },
    #[error("pinning to CPU {cpu}: {reason}")]
    Affinity { cpu: usize, reason: String },
    #[error(
        "pinning to CPU {cpu}: not among the CPUs this process may use ({allowed}); \
         `rt.cpu` is a CPU id, so it must lie inside the process's mask (taskset, CPUAffinity=)"
    )]
    CpuNotAllowed { cpu: usize, allowed: String },
    #[error("mlockall: {0} (needs root or CAP_IPC_LOCK / LimitMEMLOCK=infinity)")]
    LockMemory(std::io::Error),
    #[error("/dev/cpu_dma_latency: {0}")]
    CpuDmaLatency(std::io::Error),
    #[error("timer slack {slack_ns} ns: {source}")]
    TimerSlack {
        slack_ns: u64,
        source: std::io::Error,
    },
}

/// What the set-up achieved; kept alive for the life of the loop.
#[derive(Debug, Default)]
pub struct RtGuard {
    cpu_dma_latency: Option<File>,
    pub fifo_priority: Option<u8>,
    pub cpu: Option<usize>,
    pub memory_locked: bool,
    pub timer_slack_ns: Option<u64>,
}

impl RtGuard {
    pub fn holds_cpu_dma_latency(&self) -> bool {
        self.cpu_dma_latency.is_some()
    }

    /// One line for the start-up log.
    pub fn summary(&self) -> String {
        format!(
            "SCHED_FIFO {}, CPU {}, mlockall {}, cpu_dma_latency {}, timer slack {}",
            self.fifo_priority
                .map_or("off".to_owned(), |p| format!("priority {p}")),
            self.cpu.map_or("not pinned".to_owned(), |c| c.to_string()),
            if self.memory_locked { "on" } else { "off" },
            if self.holds_cpu_dma_latency() {
                "held at 0"
            } else {
                "not held"
            },
            self.timer_slack_ns
                .map_or("default".to_owned(), |s| format!("{s} ns")),
        )
    }
}

/// Applies `config` to the calling thread (and, for `mlockall`, the whole process).
///
/// With `required`, the first failing step is returned as the error; otherwise every failure is
/// logged as a warning and skipped.
pub fn apply_to_current_thread(config: &RtConfig, required: bool) -> Result<RtGuard, RtSetupError> {
    let mut guard = RtGuard::default();
    if let Some(cpus) = current_cpus() {
        // The first set-up in the process sees the process's mask: no loop thread has pinned
        // itself yet. Later calls keep that first reading.
        let _ = PROCESS_CPUS.set(cpus);
    }
    let outcome = |result: Result<(), RtSetupError>| -> Result<(), RtSetupError> {
        match result {
            Err(e) if required => Err(e),
            Err(e) => {
                tracing::warn!("real-time set-up step skipped: {e}");
                Ok(())
            }
            Ok(()) => Ok(()),
        }
    };

    outcome(set_timer_slack(config.timer_slack_ns).map(|()| {
        guard.timer_slack_ns = Some(config.timer_slack_ns);
    }))?;
    if config.lock_memory {
        outcome(lock_memory().map(|()| guard.memory_locked = true))?;
    }
    if config.hold_cpu_dma_latency {
        match hold_cpu_dma_latency_at_zero() {
            Ok(file) => guard.cpu_dma_latency = Some(file),
            Err(e) if required && !config.require_cpu_dma_latency => {
                tracing::warn!(
                    "real-time set-up step skipped (rt.require_cpu_dma_latency = false): {e}"
                );
            }
            Err(e) => outcome(Err(e))?,
        }
    }
    if let Some(cpu) = config.cpu {
        outcome(pin_to_cpu(cpu).map(|()| guard.cpu = Some(cpu)))?;
    }
    if config.fifo_priority > 0 {
        outcome(set_fifo_priority(config.fifo_priority).map(|()| {
            guard.fifo_priority = Some(config.fifo_priority);
        }))?;
    }
    Ok(guard)
}

/// The CPUs the process was allowed before any loop thread pinned itself: what helper threads
/// return to. Read once, by the first [`apply_to_current_thread`] (before its pinning step).
static PROCESS_CPUS: std::sync::OnceLock<libc::cpu_set_t> = std::sync::OnceLock::new();

/// The calling thread's CPU mask.
fn current_cpus() -> Option<libc::cpu_set_t> {
    // SAFETY: an all-zero cpu_set_t is a valid empty set; sched_getaffinity writes at most
    // `size_of::<cpu_set_t>()` bytes into it.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        (libc::sched_getaffinity(0, size_of::<libc::cpu_set_t>(), &mut set) == 0).then_some(set)
    }
}

/// The ids in `set`, for messages (`0,2-3` style is not needed on the machines this runs on).
fn cpu_list(set: &libc::cpu_set_t) -> String {
    let ids: Vec<String> = (0..libc::CPU_SETSIZE as usize)
        // SAFETY: CPU_ISSET reads one bit of a valid set; `cpu` is below CPU_SETSIZE.
        .filter(|&cpu| unsafe { libc::CPU_ISSET(cpu, set) })
        .map(|cpu| cpu.to_string())
        .collect();
    ids.join(",")
}

/// Returns the calling thread to ordinary scheduling: SCHED_OTHER on the process's own CPUs.
///
/// A thread inherits its creator's scheduling policy, priority and CPU mask, so a helper that a
/// real-time loop thread starts (file writers, the log thread, the watchdog) would otherwise
/// compete with the loop at its own SCHED_FIFO priority on its own core. Each such helper calls
/// this first. It goes back to the CPUs the process had before the loop pinned itself (the
/// mask of `taskset` or systemd's `CPUAffinity=`), never wider. Best effort: a helper that
/// stays at the loop's priority is slower to be scheduled, not wrong.
pub fn demote_current_thread() {
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: plain syscalls on the calling thread (pid 0) with valid, initialised arguments.
    unsafe {
        libc::sched_setscheduler(0, libc::SCHED_OTHER, &param);
        if let Some(cpus) = PROCESS_CPUS.get() {
            libc::sched_setaffinity(0, size_of::<libc::cpu_set_t>(), cpus);
        }
    }
}

fn set_timer_slack(slack_ns: u64) -> Result<(), RtSetupError> {
    // SAFETY: PR_SET_TIMERSLACK takes one unsigned long argument and touches no memory.
    let rc = unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, slack_ns as libc::c_ulong, 0, 0, 0) };
    if rc == 0 {
        Ok(())
    } else {
        Err(RtSetupError::TimerSlack {
            slack_ns,
            source: std::io::Error::last_os_error(),
        })
    }
}

fn lock_memory() -> Result<(), RtSetupError> {
    // SAFETY: mlockall takes flags only.
    let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    if rc == 0 {
        Ok(())
    } else {
        Err(RtSetupError::LockMemory(std::io::Error::last_os_error()))
    }
}

/// Writes a 32-bit 0 to `/dev/cpu_dma_latency`; the request holds while the file is open.
fn hold_cpu_dma_latency_at_zero() -> Result<File, RtSetupError> {
    let mut file = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/cpu_dma_latency")
        .map_err(RtSetupError::CpuDmaLatency)?;
    file.write_all(&0_i32.to_ne_bytes())
        .map_err(RtSetupError::CpuDmaLatency)?;
    Ok(file)
}

fn pin_to_cpu(cpu: usize) -> Result<(), RtSetupError> {
    let allowed = PROCESS_CPUS.get().copied().or_else(current_cpus);
    // SAFETY: CPU_ISSET reads one bit of a valid set; `cpu` is checked below CPU_SETSIZE.
    let in_mask = |set: &libc::cpu_set_t| {
        cpu < libc::CPU_SETSIZE as usize && unsafe { libc::CPU_ISSET(cpu, set) }
    };
    if let Some(set) = allowed.filter(|set| !in_mask(set)) {
        return Err(RtSetupError::CpuNotAllowed {
            cpu,
            allowed: cpu_list(&set),
        });
    }
    // core_affinity's `CoreId` is the kernel's CPU id; the list it returns is only the allowed
    // ones, so the id is looked up, never used as an index into it.
    if core_affinity::set_for_current(core_affinity::CoreId { id: cpu }) {
        Ok(())
    } else {
        Err(RtSetupError::Affinity {
            cpu,
            reason: "sched_setaffinity refused".to_owned(),
        })
    }
}

fn set_fifo_priority(priority: u8) -> Result<(), RtSetupError> {
    let scheduler_error = |reason: String| RtSetupError::Scheduler { priority, reason };
    let value =
        ThreadPriorityValue::try_from(priority).map_err(|e| scheduler_error(e.to_string()))?;
    thread_priority::set_thread_priority_and_policy(
        thread_priority::thread_native_id(),
        ThreadPriority::Crossplatform(value),
        ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
    )
    .map_err(|e| scheduler_error(format!("{e:?}")))
}
