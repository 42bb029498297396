//! The timer baseline: a cyclictest-style loop, the best wake-up latency this machine gives a
//! 1 kHz thread with the daemon's RT settings and no work to do.

use std::time::Duration;

use hdrhistogram::Histogram;
use plant_sim::serve::clock::{Clock, MonotonicClock, TickSchedule};
use plant_sim::serve::rt_setup::{apply_to_current_thread, RtConfig};

use super::figure::{latency_histogram, record};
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
            let clock = MonotonicClock::new();
            let mut wake_latency = latency_histogram();
            let mut schedule = TickSchedule::new(clock.now_ns() + PERIOD_NS, PERIOD_NS);
            let mut missed_deadlines = 0;
            for _ in 0..ticks {
                let deadline = schedule.next_deadline_ns();
                let woke = clock.sleep_until_ns(deadline);
                record(&mut wake_latency, woke.saturating_sub(deadline));
                missed_deadlines += schedule.advance(woke);
            }
            TimerRun {
                wake_latency,
                missed_deadlines,
                shortfall: rt_shortfall(&rt, &guard),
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
        let normal = RtConfig {
            fifo_priority: 0,
            ..RtConfig::default()
        };
        let run = run(normal, SHORT_RUN).unwrap();
        let expected = SHORT_RUN.as_nanos() as u64 / PERIOD_NS;
        assert_eq!(run.wake_latency.len(), expected);
    }
}
