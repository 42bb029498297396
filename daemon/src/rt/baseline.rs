//! A cyclictest-style baseline: the same absolute `clock_nanosleep` 1 kHz loop under the same
//! RT settings, doing nothing but measuring its wake-up latency. The daemon's own wake-up
//! latency is judged against this figure measured on the same machine in the same session.

use std::sync::atomic::{AtomicBool, Ordering};

use hdrhistogram::Histogram;

use crate::timing::new_histogram;
use auvms_runtime::{Clock, MonotonicClock, TickSchedule};

/// Wake-up latency (ns) of `ticks` ticks at `period_ns`, and the missed deadlines.
pub fn measure_wake_latency(
    ticks: u64,
    period_ns: u64,
    stop: &AtomicBool,
) -> (Histogram<u64>, u64) {
    let clock = MonotonicClock::new();
    let mut histogram = new_histogram();
    let mut schedule = TickSchedule::new(clock.now_ns() + period_ns, period_ns);
    let mut missed = 0;
    for _ in 0..ticks {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        let deadline = schedule.next_deadline_ns();
        let woke = clock.sleep_until_ns(deadline);
        histogram.saturating_record(woke.saturating_sub(deadline));
        missed += schedule.advance(clock.now_ns());
    }
    (histogram, missed)
}
