//! `--load`: a CPU hog on the other cores while the latency steps run, to show how the figures
//! hold up when the machine is busy. stress-ng where installed, else a busy-loop thread per
//! core; both at normal priority, so they compete with everything but the SCHED_FIFO threads.

use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;

/// A running CPU hog; stops when dropped.
pub enum CpuHog {
    StressNg(Child),
    BusyLoops {
        stop: Arc<AtomicBool>,
        threads: Vec<JoinHandle<()>>,
    },
}

impl CpuHog {
    /// Starts a hog pinned to `cpus`.
    pub fn start(cpus: &[usize]) -> Self {
        if let Some(child) = start_stress_ng(cpus) {
            return Self::StressNg(child);
        }
        let stop = Arc::new(AtomicBool::new(false));
        let threads = cpus
            .iter()
            .map(|&cpu| {
                let stop = Arc::clone(&stop);
                std::thread::spawn(move || {
                    core_affinity::set_for_current(core_affinity::CoreId { id: cpu });
                    let mut x = 0u64;
                    while !stop.load(Ordering::Relaxed) {
                        x = std::hint::black_box(
                            x.wrapping_mul(6364136223846793005).wrapping_add(1),
                        );
                    }
                })
            })
            .collect();
        Self::BusyLoops { stop, threads }
    }

    /// What is running, for the report.
    pub fn describe(&self) -> &'static str {
        match self {
            Self::StressNg(_) => "stress-ng --cpu on the other core(s)",
            Self::BusyLoops { .. } => "built-in busy loop on the other core(s)",
        }
    }
}

fn start_stress_ng(cpus: &[usize]) -> Option<Child> {
    let list = cpus
        .iter()
        .map(usize::to_string)
        .collect::<Vec<_>>()
        .join(",");
    Command::new("stress-ng")
        .args([
            "--cpu",
            &cpus.len().to_string(),
            "--taskset",
            &list,
            "--quiet",
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .ok()
}

impl Drop for CpuHog {
    fn drop(&mut self) {
        match self {
            Self::StressNg(child) => {
                // SIGTERM lets stress-ng stop its worker processes; SIGKILL would orphan them.
                // SAFETY: signalling our own child by its pid.
                unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
                let _ = child.wait();
            }
            Self::BusyLoops { stop, threads } => {
                stop.store(true, Ordering::Relaxed);
                for thread in threads.drain(..) {
                    let _ = thread.join();
                }
            }
        }
    }
}
