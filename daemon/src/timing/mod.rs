//! Timing records of one run: HdrHistograms filled by the real-time loop, interval histograms
//! streamed to a writer thread, and the files written at the end of the run.
//!
//! The loop only calls [`RunTiming::record`], [`RunTiming::count_missed`] and friends, and
//! [`RunTiming::maybe_rotate`] once per tick: all histograms are allocated before the run with
//! fixed bounds (no auto-resize), interval histograms circulate through a fixed pool, and the
//! `.hlog` text is produced by a normal-priority thread ([`collector`]). Files are written by
//! [`RunTiming::finish`] after the loop has left the run.

pub mod collector;
pub mod report;

use hdrhistogram::Histogram;

pub use report::{HistogramSummary, TimingSummary};

/// Highest recordable value, ns (10 s); larger values saturate rather than fail.
pub const HIGHEST_TRACKABLE_NS: u64 = 10_000_000_000;
/// Significant decimal digits kept by every histogram.
pub const SIGNIFICANT_DIGITS: u8 = 3;

/// The timing figures of DESIGN.md section 4, each one histogram in ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Metric {
    /// Actual wake-up minus the tick's deadline (realtime mode only).
    WakeLatency = 0,
    /// Time between consecutive wake-ups (realtime mode only).
    LoopPeriod = 1,
    /// From the state in hand to the command published.
    Compute = 2,
    /// The state's publish time to the moment the controller read it.
    StateAge = 3,
    /// State k published to command k received, measured at the plant.
    RoundTrip = 4,
    /// Age of the command the plant applied, at the time it applied it.
    CommandAge = 5,
}

impl Metric {
    pub const COUNT: usize = 6;
    pub const ALL: [Metric; Metric::COUNT] = [
        Metric::WakeLatency,
        Metric::LoopPeriod,
        Metric::Compute,
        Metric::StateAge,
        Metric::RoundTrip,
        Metric::CommandAge,
    ];

    /// File stem and `timing.json` key.
    pub fn name(self) -> &'static str {
        match self {
            Metric::WakeLatency => "wake_latency_ns",
            Metric::LoopPeriod => "loop_period_ns",
            Metric::Compute => "compute_ns",
            Metric::StateAge => "state_age_ns",
            Metric::RoundTrip => "round_trip_ns",
            Metric::CommandAge => "command_age_ns",
        }
    }
}

/// A histogram with this module's bounds.
pub fn new_histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(1, HIGHEST_TRACKABLE_NS, SIGNIFICANT_DIGITS)
        .expect("constant histogram bounds are valid")
}

/// The six histograms of one interval, with its span on `CLOCK_MONOTONIC`.
pub struct IntervalBatch {
    pub start_ns: u64,
    pub end_ns: u64,
    /// Wall-clock time of the run's start, the `.hlog` BaseTime.
    pub run_start_wall: std::time::SystemTime,
    pub histograms: [Histogram<u64>; Metric::COUNT],
}

impl IntervalBatch {
    fn new() -> Box<Self> {
        Box::new(Self {
            start_ns: 0,
            end_ns: 0,
            run_start_wall: std::time::SystemTime::UNIX_EPOCH,
            histograms: std::array::from_fn(|_| new_histogram()),
        })
    }
}

/// Counters of a run that are not distributions.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct RunCounters {
    /// Ticks served.
    pub ticks: u64,
    /// Deadlines skipped because the loop was late.
    pub missed_deadlines: u64,
    /// Ticks that found no fresh state in time.
    pub stale_ticks: u64,
    /// Ticks without a fresh state that published a SAFE command.
    pub safe_ticks: u64,
    /// States refused (wrong header, other run, sequence going backwards, non-finite).
    pub rejected_states: u64,
    /// Times the controller went SAFE (a transition, not a tick).
    pub safe_entries: u64,
    /// Commands whose law output was not finite, published as a zero SAFE command instead.
    pub non_finite_commands: u64,
    /// Commands clamped onto the actuator limits by the check before publishing.
    pub clamped_commands: u64,
}

/// All timing of one run. Built before the run starts (it allocates), used by the loop (it does
/// not), finished after the run (it writes files).
pub struct RunTiming {
    totals: [Histogram<u64>; Metric::COUNT],
    current: Option<Box<IntervalBatch>>,
    interval_ns: u64,
    counters: RunCounters,
    collector: collector::Collector,
}

/// Interval histograms in circulation: one being filled, one being written, one spare.
const INTERVAL_POOL: usize = 3;

impl RunTiming {
    /// Allocates every histogram of a run and starts the `.hlog` writer thread; `interval_ns` is
    /// the span of one `.hlog` interval.
    pub fn new(interval_ns: u64) -> std::io::Result<Self> {
        let collector = collector::Collector::start(INTERVAL_POOL - 1, IntervalBatch::new)?;
        Ok(Self {
            totals: std::array::from_fn(|_| new_histogram()),
            current: Some(IntervalBatch::new()),
            interval_ns: interval_ns.max(1),
            counters: RunCounters::default(),
            collector,
        })
    }

    /// Marks the start of the run (the first interval starts here).
    pub fn start(&mut self, now_ns: u64) {
        if let Some(batch) = self.current.as_mut() {
            batch.start_ns = now_ns;
            batch.run_start_wall = std::time::SystemTime::now();
        }
    }

    /// Records one value. Never allocates; values beyond the bounds saturate.
    pub fn record(&mut self, metric: Metric, value_ns: u64) {
        let i = metric as usize;
        self.totals[i].saturating_record(value_ns);
        if let Some(batch) = self.current.as_mut() {
            batch.histograms[i].saturating_record(value_ns);
        }
    }

    pub fn counters(&self) -> &RunCounters {
        &self.counters
    }

    pub fn counters_mut(&mut self) -> &mut RunCounters {
        &mut self.counters
    }

    /// Hands the current interval to the writer thread when it has lasted `interval_ns`, and
    /// continues in a spare. Without a spare at hand (the writer is behind), the current
    /// interval simply grows: nothing is lost and nothing waits.
    pub fn maybe_rotate(&mut self, now_ns: u64) {
        let due = self
            .current
            .as_ref()
            .is_some_and(|b| now_ns.saturating_sub(b.start_ns) >= self.interval_ns);
        if !due {
            return;
        }
        let Some(mut spare) = self.collector.try_take_spare() else {
            return;
        };
        spare.start_ns = now_ns;
        spare.run_start_wall = self
            .current
            .as_ref()
            .map_or(std::time::SystemTime::UNIX_EPOCH, |b| b.run_start_wall);
        if let Some(mut full) = self.current.replace(spare) {
            full.end_ns = now_ns;
            self.collector.hand_over(full);
        }
    }

    /// Ends the run: flushes the last interval, waits for the writer thread, and returns the
    /// summary and the `.hlog` texts.
    pub fn finish(mut self, end_ns: u64) -> FinishedTiming {
        if let Some(mut last) = self.current.take() {
            last.end_ns = end_ns.max(last.start_ns);
            self.collector.hand_over(last);
        }
        let hlogs = self.collector.finish();
        FinishedTiming {
            summary: TimingSummary::new(&self.totals, self.counters),
            totals: self.totals,
            hlogs,
        }
    }
}

/// A finished run's timing, ready to be written.
pub struct FinishedTiming {
    pub summary: TimingSummary,
    pub totals: [Histogram<u64>; Metric::COUNT],
    /// `.hlog` text per metric, in [`Metric::ALL`] order.
    pub hlogs: Vec<Vec<u8>>,
}

#[cfg(test)]
mod tests {
    use super::*;

    const INTERVAL_NS: u64 = 1_000_000_000;

    #[test]
    fn every_recorded_value_reaches_both_the_total_and_the_interval_logs() {
        let mut timing = RunTiming::new(INTERVAL_NS).unwrap();
        timing.start(0);
        for tick in 0..2_500_u64 {
            let now = tick * 1_000_000;
            timing.record(Metric::Compute, 10_000 + tick);
            timing.maybe_rotate(now);
        }
        let finished = timing.finish(2_500_000_000);
        assert_eq!(finished.totals[Metric::Compute as usize].len(), 2_500);
        let text = &finished.hlogs[Metric::Compute as usize];
        let mut total = 0;
        for entry in hdrhistogram::serialization::interval_log::IntervalLogIterator::new(text) {
            if let hdrhistogram::serialization::interval_log::LogEntry::Interval(interval) =
                entry.unwrap()
            {
                let bytes = base64_decode(interval.encoded_histogram());
                let h: Histogram<u64> = hdrhistogram::serialization::Deserializer::new()
                    .deserialize(&mut bytes.as_slice())
                    .unwrap();
                total += h.len();
            }
        }
        assert_eq!(total, 2_500);
    }

    #[test]
    fn values_beyond_the_bounds_saturate_instead_of_failing() {
        let mut timing = RunTiming::new(INTERVAL_NS).unwrap();
        timing.record(Metric::WakeLatency, u64::MAX);
        let finished = timing.finish(1);
        assert_eq!(finished.summary.histogram(Metric::WakeLatency).count, 1);
        assert!(finished.summary.histogram(Metric::WakeLatency).max >= HIGHEST_TRACKABLE_NS);
    }

    fn base64_decode(text: &str) -> Vec<u8> {
        use base64::Engine as _;
        base64::engine::general_purpose::STANDARD
            .decode(text)
            .expect("valid base64")
    }
}
