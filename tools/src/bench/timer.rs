//! The timer baseline: a cyclictest-style loop, the best wake-up latency this machine gives a
//! 1 kHz thread with the daemon's RT settings and no work to do.

use std::time::Duration;

use hdrhistogram::Histogram;

use super::figure::{latency_histogram, record};
use super::rt::{apply_to_current_thread, RtSettings, Schedule};

/// The daemon's control period.
pub const PERIOD_NS: u64 = 1_000_000;

/// What a timer run measured.
#[derive(Debug)]
pub struct TimerRun {
    /// Actual wake-up minus deadline, ns.
    pub wake_latency: Histogram<u64>,
    pub missed_deadlines: u64,
    pub warnings: Vec<String>,
}

/// Runs the loop for `duration` on a fresh thread set up with `settings`.
pub fn run(settings: RtSettings, duration: Duration) -> std::io::Result<TimerRun> {
    let ticks = duration.as_nanos() as u64 / PERIOD_NS;
    std::thread::Builder::new()
        .name("bench-timer".into())
        .spawn(move || {
            let guard = apply_to_current_thread(settings);
            let mut wake_latency = latency_histogram();
            let mut schedule = Schedule::starting_now(PERIOD_NS);
            for _ in 0..ticks {
                let (deadline, woke) = schedule.wait_next();
                record(&mut wake_latency, woke.saturating_sub(deadline));
            }
            TimerRun {
                wake_latency,
                missed_deadlines: schedule.missed,
                warnings: guard.warnings.clone(),
            }
        })?
        .join()
        .map_err(|_| std::io::Error::other("the timer thread panicked"))
}

#[cfg(test)]
mod tests {
    use super::*;

    const SHORT_RUN: Duration = Duration::from_millis(50);

    #[test]
    fn a_timer_run_records_one_wake_up_per_period() {
        let normal = RtSettings {
            fifo_priority: None,
            cpu: None,
        };
        let run = run(normal, SHORT_RUN).unwrap();
        let expected = SHORT_RUN.as_nanos() as u64 / PERIOD_NS;
        assert_eq!(run.wake_latency.len(), expected);
    }
}
