//! Real-time set-up of a measuring thread and the absolute-deadline clock.
//!
//! The benchmark's timer loop and event-driven IPC baseline must run with the same settings
//! as the daemon's loop, otherwise the ratios compare different things: SCHED_FIFO at the
//! daemon's priority, pinned to one core, memory locked, `/dev/cpu_dma_latency` held at 0
//! (which keeps the vCPU from halting: waking a halted vCPU costs about 40 us), timer slack
//! 1 ns. Each step is best effort: a failure is returned as a warning, so a benchmark run
//! without root still measures something and says what it lacked.
//!
//! This is the same set-up the daemon's `rt` module performs; it lives here until that module
//! exists and should then be replaced by it.

use std::fs::File;
use std::io::Write;

/// How a measuring thread is made real-time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RtSettings {
    /// SCHED_FIFO priority, 1..=99; `None` keeps the normal (CFS) scheduler, for threads that
    /// busy-poll (a spinning SCHED_FIFO thread is throttled by the kernel for about 50 ms every
    /// second).
    pub fifo_priority: Option<u8>,
    /// Core to pin the thread to.
    pub cpu: Option<usize>,
}

/// Keeps `/dev/cpu_dma_latency` at 0 while alive (the kernel restores the old constraint when
/// the file is closed), and lists the set-up steps that failed.
#[derive(Debug)]
pub struct RtGuard {
    _dma_latency: Option<File>,
    pub warnings: Vec<String>,
}

const DMA_LATENCY_PATH: &str = "/dev/cpu_dma_latency";
const TIMER_SLACK_NS: libc::c_ulong = 1;

/// Applies `settings` to the calling thread (and `mlockall` to the process).
pub fn apply_to_current_thread(settings: RtSettings) -> RtGuard {
    let mut warnings = Vec::new();
    if let Some(cpu) = settings.cpu {
        if !core_affinity::set_for_current(core_affinity::CoreId { id: cpu }) {
            warnings.push(format!("could not pin the thread to CPU {cpu}"));
        }
    }
    // SAFETY: plain syscalls on the calling thread/process with valid arguments.
    unsafe {
        if libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) != 0 {
            warnings.push(format!("mlockall failed: {}", std::io::Error::last_os_error()));
        }
        if libc::prctl(libc::PR_SET_TIMERSLACK, TIMER_SLACK_NS) != 0 {
            warnings.push(format!(
                "setting the timer slack failed: {}",
                std::io::Error::last_os_error()
            ));
        }
        if let Some(priority) = settings.fifo_priority {
            let param = libc::sched_param {
                sched_priority: i32::from(priority),
            };
            let rc = libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param);
            if rc != 0 {
                warnings.push(format!(
                    "SCHED_FIFO priority {priority} refused: {}",
                    std::io::Error::from_raw_os_error(rc)
                ));
            }
        }
    }
    let dma_latency = match File::options().write(true).open(DMA_LATENCY_PATH) {
        Ok(mut file) => match file.write_all(&0i32.to_ne_bytes()) {
            Ok(()) => Some(file),
            Err(e) => {
                warnings.push(format!("writing 0 to {DMA_LATENCY_PATH} failed: {e}"));
                None
            }
        },
        Err(e) => {
            warnings.push(format!("opening {DMA_LATENCY_PATH} failed: {e}"));
            None
        }
    };
    RtGuard {
        _dma_latency: dma_latency,
        warnings,
    }
}

/// `CLOCK_MONOTONIC` now, ns.
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid out-pointer; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Sleeps until `CLOCK_MONOTONIC` reaches `deadline_ns` (absolute, so the work done between
/// two sleeps never shifts the schedule). Returns at once for a deadline in the past.
pub fn sleep_until_ns(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    // EINTR (a signal) just ends the sleep early; the caller measures the actual wake time.
    // SAFETY: valid timespec, null remainder is allowed with TIMER_ABSTIME.
    unsafe {
        libc::clock_nanosleep(
            libc::CLOCK_MONOTONIC,
            libc::TIMER_ABSTIME,
            &ts,
            std::ptr::null_mut(),
        )
    };
}

/// Absolute 1 kHz-style schedule: `t_k = t_0 + k * period`; a late tick skips to the next
/// future deadline instead of bursting to catch up.
#[derive(Debug, Clone, Copy)]
pub struct Schedule {
    next_ns: u64,
    period_ns: u64,
    /// Deadlines skipped because the thread woke after the following one had passed.
    pub missed: u64,
}

impl Schedule {
    pub fn starting_now(period_ns: u64) -> Self {
        Self {
            next_ns: monotonic_ns() + period_ns,
            period_ns,
            missed: 0,
        }
    }

    /// Sleeps until the next deadline; returns `(deadline_ns, woke_ns)`.
    pub fn wait_next(&mut self) -> (u64, u64) {
        let deadline = self.next_ns;
        sleep_until_ns(deadline);
        let woke = monotonic_ns();
        self.next_ns = deadline + self.period_ns;
        if woke >= self.next_ns {
            let behind = (woke - self.next_ns) / self.period_ns + 1;
            self.missed += behind;
            self.next_ns += behind * self.period_ns;
        }
        (deadline, woke)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PERIOD_NS: u64 = 1_000_000;

    #[test]
    fn a_late_tick_skips_to_the_next_future_deadline() {
        let mut schedule = Schedule::starting_now(PERIOD_NS);
        schedule.wait_next();
        std::thread::sleep(std::time::Duration::from_millis(5));
        let (deadline, woke) = schedule.wait_next();
        assert!(woke >= deadline);
        assert!(schedule.missed >= 3, "missed {}", schedule.missed);
        assert!(schedule.next_ns > monotonic_ns() - PERIOD_NS);
    }

    #[test]
    fn sleeping_until_a_past_deadline_returns_at_once() {
        let start = monotonic_ns();
        sleep_until_ns(start - PERIOD_NS);
        assert!(monotonic_ns() - start < 100 * PERIOD_NS);
    }
}
