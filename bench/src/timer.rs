//! The timer baseline: the daemon's own cyclictest-style loop
//! ([`auvms_daemon::rt::baseline`]), the best wake-up latency this machine gives a 1 kHz
//! thread with the daemon's RT settings and no work to do, run on a thread of its own.

use std::sync::atomic::AtomicBool;
use std::time::Duration;

use auvms_daemon::rt::baseline::measure_wake_latency;

use auvms_runtime::rt_setup::{apply_to_current_thread, RtConfig};
use hdrhistogram::Histogram;

use super::rt_shortfall;

/// The daemon's control period.
pub const PERIOD_NS: u64 = 1_000_000;

/// What a timer run measured.
#[derive(Debug)]
pub struct TimerRun {
    /// Actual wake-up minus deadline, ns.
    pub wake_latency: Histogram<u64>,
    pub missed_deadlines: u64,
    /// RT set-up steps that did not take effect.
    pub shortfall: Option<String>,
}

/// Runs the loop for `duration` on a fresh thread set up with `rt`.
pub fn run(rt: RtConfig, duration: Duration) -> std::io::Result<TimerRun> {
    let ticks = duration.as_nanos() as u64 / PERIOD_NS;
    std::thread::Builder::new()
        .name("bench-timer".into())
        .spawn(move || {
            // Best effort never fails; shortfalls are reported with the figure.
            let guard = apply_to_current_thread(&rt, false).unwrap_or_default();
            let never = AtomicBool::new(false);
            let (wake_latency, missed_deadlines) = measure_wake_latency(ticks, PERIOD_NS, &never);
            TimerRun {
                wake_latency,
                missed_deadlines,
                shortfall: rt_shortfall(&rt, &guard),
            }
        })?
        .join()
        .map_err(|_| std::io::Error::other("the timer thread panicked"))
}
