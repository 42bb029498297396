//! Timing records of one run: HdrHistograms filled by the real-time loop, and the files they
//! end up in, written while the run goes.
//!
//! The loop only calls [`RunTiming::start`], [`RunTiming::record`], the counters and
//! [`RunTiming::maybe_rotate`] once per tick. Every histogram is allocated before the run with
//! fixed bounds (no auto-resize); interval histograms circulate between the loop and a
//! normal-priority writer thread ([`collector`]) through two bounded channels, so nothing is
//! allocated, nothing blocks and nothing is written by the loop. The writer appends each
//! finished interval to the run's `.hlog` files at once, adds it into the run totals it keeps,
//! and rewrites the run's `.hgrm`, `timing.json` and `summary.json` ([`files`]): a controller
//! killed mid-run leaves every interval but the one it was in, and a day-long run holds the same
//! memory as a minute-long one. When the run ends, its final files and `summary.json` are
//! written off the loop ([`summary`]).

pub mod collector;
pub mod files;
pub mod report;
pub mod summary;

use std::path::PathBuf;
use std::time::SystemTime;

use auvms_runtime::LoopMode;
use hdrhistogram::Histogram;

pub use auvms_runtime::host::HostSteal;
pub use report::{HistogramSummary, TimingSummary};

/// Highest recordable value, ns (10 s); larger values saturate rather than fail.
pub const HIGHEST_TRACKABLE_NS: u64 = 10_000_000_000;
/// Significant decimal digits kept by every histogram.
pub const SIGNIFICANT_DIGITS: u8 = 3;

/// The timing figures of docs/timing.md ("What is recorded"), each one histogram in ns.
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

/// One histogram per [`Metric`], in [`Metric::ALL`] order.
pub type HistogramSet = [Histogram<u64>; Metric::COUNT];

/// A [`HistogramSet`] of empty histograms with this module's bounds.
pub fn new_histogram_set() -> HistogramSet {
    std::array::from_fn(|_| new_histogram())
}

/// The six histograms of one interval, with its span on `CLOCK_MONOTONIC` and the run's
/// counters at its end.
pub struct IntervalBatch {
    pub start_ns: u64,
    pub end_ns: u64,
    pub counters: RunCounters,
    pub histograms: HistogramSet,
}

impl IntervalBatch {
    fn new() -> Box<Self> {
        Box::new(Self {
            start_ns: 0,
            end_ns: 0,
            counters: RunCounters::default(),
            histograms: new_histogram_set(),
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
    /// Ticks without a fresh state that published a DEGRADED command (the law on its
    /// prediction).
    pub degraded_ticks: u64,
    /// Ticks without a fresh state that published a SAFE command.
    pub safe_ticks: u64,
    /// States refused (wrong header, other run, sequence going backwards, non-finite).
    pub rejected_states: u64,
    /// Times the controller went DEGRADED (a transition, not a tick).
    pub degraded_entries: u64,
    /// Times the controller went SAFE (a transition, not a tick).
    pub safe_entries: u64,
    /// Stretches of stale ticks in a row, by length.
    pub stall_episodes: StallEpisodes,
    /// Commands whose law output was not finite, published as a zero SAFE command instead.
    pub non_finite_commands: u64,
    /// Commands clamped onto the actuator limits by the check before publishing.
    pub clamped_commands: u64,
    /// Timing intervals that ran past `timing.interval_s` because the file writer had not yet
    /// given back a spare set of histograms; their values are kept, in a longer interval.
    pub late_intervals: u64,
    /// The external reference's messages and staleness (`reference_source = "external"`;
    /// zero otherwise).
    pub external_reference: crate::rt::external::ReferenceCounters,
}

/// Loop periods (wake-up to wake-up) counted by how far they ran past the nominal period:
/// under [`LoopGaps::LATE_MS`]`[0]`, between consecutive bounds, and beyond the last.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LoopGaps {
    pub counts: [u64; LoopGaps::LATE_MS.len() + 1],
}

impl LoopGaps {
    /// Bounds of the buckets: a period this many ms or more past the nominal one, ms.
    pub const LATE_MS: [u64; 5] = [1, 2, 5, 10, 50];

    /// Counts a loop period of `gap_ns` on a loop of period `period_ns`.
    pub fn count(&mut self, gap_ns: u64, period_ns: u64) {
        self.count_many(gap_ns, period_ns, 1);
    }

    fn count_many(&mut self, gap_ns: u64, period_ns: u64, n: u64) {
        let late_ns = gap_ns.saturating_sub(period_ns);
        let bucket = Self::LATE_MS
            .iter()
            .position(|&bound| late_ns < bound * 1_000_000)
            .unwrap_or(Self::LATE_MS.len());
        self.counts[bucket] += n;
    }

    /// The gaps of a loop-period histogram (its values' bucket resolution is far below 1 ms).
    pub fn of_histogram(periods: &Histogram<u64>, period_ns: u64) -> Self {
        let mut gaps = Self::default();
        for v in periods.iter_recorded() {
            gaps.count_many(v.value_iterated_to(), period_ns, v.count_at_value());
        }
        gaps
    }

    /// Each bucket's label (`"<1ms"`, `"1-2ms"`, ..., `">=50ms"` late) and count.
    pub fn labelled(&self) -> impl Iterator<Item = (String, u64)> + '_ {
        const B: [u64; 5] = LoopGaps::LATE_MS;
        std::iter::once(format!("<{}ms", B[0]))
            .chain(B.windows(2).map(|w| format!("{}-{}ms", w[0], w[1])))
            .chain(std::iter::once(format!(">={}ms", B[B.len() - 1])))
            .zip(self.counts.iter().copied())
    }
}

impl serde::Serialize for LoopGaps {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_map(self.labelled())
    }
}

/// Stretches of ticks without a fresh state, counted by their length: the buckets' upper
/// bounds are [`StallEpisodes::UPPER_MS`] (the last one open).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StallEpisodes {
    pub counts: [u64; StallEpisodes::UPPER_MS.len() + 1],
}

impl StallEpisodes {
    /// Upper bounds (included) of the buckets, ms.
    pub const UPPER_MS: [u64; 7] = [1, 2, 5, 10, 50, 100, 1000];

    /// Counts an episode of `ticks` stale ticks on a loop of period `period_ns`.
    pub fn count(&mut self, ticks: u64, period_ns: u64) {
        let length_ns = ticks.saturating_mul(period_ns);
        let bucket = Self::UPPER_MS
            .iter()
            .position(|&upper| length_ns <= upper * 1_000_000)
            .unwrap_or(Self::UPPER_MS.len());
        self.counts[bucket] += 1;
    }

    /// The episodes counted.
    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }

    /// Each bucket's label (`"<=1ms"`, ..., `">1000ms"`) and count.
    pub fn labelled(&self) -> impl Iterator<Item = (String, u64)> + '_ {
        let last = Self::UPPER_MS[Self::UPPER_MS.len() - 1];
        Self::UPPER_MS
            .iter()
            .map(|upper| format!("<={upper}ms"))
            .chain(std::iter::once(format!(">{last}ms")))
            .zip(self.counts.iter().copied())
    }
}

impl serde::Serialize for StallEpisodes {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_map(self.labelled())
    }
}

/// Where a run's files go: `{output_dir}/run-{run_id}/`, and the mode they record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunFiles {
    pub output_dir: PathBuf,
    pub mode: LoopMode,
}

/// The start of a run, as the writer thread learns it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunStart {
    pub run_id: u64,
    /// `CLOCK_MONOTONIC` at the start; interval timestamps count from here.
    pub start_ns: u64,
    /// Wall-clock time of the start, the `.hlog` StartTime and BaseTime.
    pub wall: SystemTime,
}

/// All timing of one run. Built before the run starts (it allocates and starts the writer
/// thread), used by the loop (it does not allocate, block or write), finished after the run.
pub struct RunTiming {
    current: Option<Box<IntervalBatch>>,
    interval_ns: u64,
    counters: RunCounters,
    /// The current interval is due but still running (no spare set back from the writer).
    overdue: bool,
    collector: collector::Collector,
}

/// Interval histogram sets in circulation: one being filled, one being written, one spare.
const INTERVAL_POOL: usize = 3;

impl RunTiming {
    /// Allocates every histogram of a run and starts its writer thread; `interval_ns` is the
    /// span of one `.hlog` interval.
    pub fn new(interval_ns: u64, files: RunFiles) -> std::io::Result<Self> {
        Self::with_files(interval_ns, Some(files))
    }

    /// The same, for a run that leaves no files (the loop's unit tests): the writer thread
    /// only adds the intervals into the totals.
    pub fn without_files(interval_ns: u64) -> std::io::Result<Self> {
        Self::with_files(interval_ns, None)
    }

    fn with_files(interval_ns: u64, files: Option<RunFiles>) -> std::io::Result<Self> {
        let collector = collector::Collector::start(INTERVAL_POOL - 1, IntervalBatch::new, files)?;
        Ok(Self {
            current: Some(IntervalBatch::new()),
            interval_ns: interval_ns.max(1),
            counters: RunCounters::default(),
            overdue: false,
            collector,
        })
    }

    /// Marks the start of run `run_id` (the first interval starts here); the writer thread
    /// creates the run's folder and files.
    pub fn start(&mut self, run_id: u64, now_ns: u64) {
        if let Some(batch) = self.current.as_mut() {
            batch.start_ns = now_ns;
        }
        self.collector.announce(RunStart {
            run_id,
            start_ns: now_ns,
            wall: SystemTime::now(),
        });
    }

    /// Records one value. Never allocates; values beyond the bounds saturate.
    pub fn record(&mut self, metric: Metric, value_ns: u64) {
        if let Some(batch) = self.current.as_mut() {
            batch.histograms[metric as usize].saturating_record(value_ns);
        }
    }

    pub fn counters(&self) -> &RunCounters {
        &self.counters
    }

    pub fn counters_mut(&mut self) -> &mut RunCounters {
        &mut self.counters
    }

    /// Hands the current interval to the writer thread when it has lasted `interval_ns`, and
    /// continues in the spare set the writer has returned. Without a spare at hand (the writer
    /// is behind), the current interval simply runs on and is counted once in
    /// [`RunCounters::late_intervals`]: no value is lost, nothing is allocated, nothing waits.
    pub fn maybe_rotate(&mut self, now_ns: u64) {
        let due = self
            .current
            .as_ref()
            .is_some_and(|b| now_ns.saturating_sub(b.start_ns) >= self.interval_ns);
        if !due {
            return;
        }
        let Some(mut spare) = self.collector.try_take_spare() else {
            if !self.overdue {
                self.overdue = true;
                self.counters.late_intervals += 1;
            }
            return;
        };
        self.overdue = false;
        spare.start_ns = now_ns;
        if let Some(mut full) = self.current.replace(spare) {
            full.end_ns = now_ns;
            full.counters = self.counters;
            self.collector.hand_over(full);
        }
    }

    /// Ends the run: hands over the last interval, waits for the writer thread, and returns
    /// the run's totals (the sum of its intervals).
    pub fn finish(mut self, end_ns: u64) -> FinishedTiming {
        if let Some(mut last) = self.current.take() {
            last.end_ns = end_ns.max(last.start_ns);
            last.counters = self.counters;
            self.collector.hand_over(last);
        }
        let written = self.collector.finish();
        FinishedTiming {
            summary: TimingSummary::new(&written.totals, self.counters),
            totals: written.totals,
            run_dir: written.run_dir,
            intervals: written.intervals,
        }
    }
}

/// A finished run's timing, ready for its final files.
pub struct FinishedTiming {
    pub summary: TimingSummary,
    /// The whole run per metric, in [`Metric::ALL`] order: the sum of its `.hlog` intervals.
    pub totals: HistogramSet,
    /// The run's folder, if the writer could create it.
    pub run_dir: Option<PathBuf>,
    /// Intervals the writer received (each one `.hlog` line per metric).
    pub intervals: u64,
}

#[cfg(test)]
mod stall_tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn loop_periods_are_counted_by_how_late_they_ran_from_a_histogram() {
        let mut periods = new_histogram();
        for (gap_ms, n) in [
            (1.0, 900),
            (1.5, 50),
            (2.2, 20),
            (4.0, 10),
            (9.0, 5),
            (30.0, 2),
            (103.0, 1),
        ] {
            periods.record_n((gap_ms * MS as f64) as u64, n).unwrap();
        }
        let gaps = LoopGaps::of_histogram(&periods, MS);
        assert_eq!(gaps.counts, [950, 20, 10, 5, 2, 1]);
        let labels: Vec<String> = gaps.labelled().map(|(l, _)| l).collect();
        assert_eq!(
            labels,
            ["<1ms", "1-2ms", "2-5ms", "5-10ms", "10-50ms", ">=50ms"]
        );
    }

    #[test]
    fn stall_episodes_are_counted_by_their_length() {
        let mut e = StallEpisodes::default();
        for ticks in [1, 1, 2, 3, 10, 11, 100, 101, 5000] {
            e.count(ticks, MS);
        }
        assert_eq!(e.counts, [2, 1, 1, 1, 1, 1, 1, 1]);
        assert_eq!(e.total(), 9);
        let json = serde_json::to_value(e).unwrap();
        assert_eq!(json["<=1ms"], 2);
        assert_eq!(json[">1000ms"], 1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hdrhistogram::serialization::interval_log::{IntervalLogIterator, LogEntry};

    const INTERVAL_NS: u64 = 1_000_000_000;
    const TICK_NS: u64 = 1_000_000;
    const RUN: u64 = 7;
    /// How long a test waits for the writer thread.
    const WRITER_WAIT: std::time::Duration = std::time::Duration::from_secs(10);

    /// A scratch output folder, removed when dropped.
    struct Scratch(PathBuf);

    impl Scratch {
        fn new(test: &str) -> Self {
            let path = std::env::temp_dir()
                .join(format!("auvms-daemon-timing-{test}-{}", std::process::id()));
            let _ = std::fs::remove_dir_all(&path);
            Self(path)
        }

        fn files(&self) -> RunFiles {
            RunFiles {
                output_dir: self.0.clone(),
                mode: LoopMode::Realtime,
            }
        }

        fn hlog(&self, metric: Metric) -> PathBuf {
            report::run_dir(&self.0, RUN).join(files::hlog_name(metric))
        }
    }

    impl Drop for Scratch {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    /// Interval count and total value count of an `.hlog`, read with the hdrhistogram crate.
    fn read_hlog(path: &std::path::Path) -> (usize, u64) {
        let text = std::fs::read(path).unwrap_or_default();
        let mut intervals = 0;
        let mut total = 0;
        for entry in IntervalLogIterator::new(&text) {
            if let LogEntry::Interval(interval) = entry.unwrap() {
                let bytes = base64_decode(interval.encoded_histogram());
                let h: Histogram<u64> = hdrhistogram::serialization::Deserializer::new()
                    .deserialize(&mut bytes.as_slice())
                    .unwrap();
                intervals += 1;
                total += h.len();
            }
        }
        (intervals, total)
    }

    /// Runs `ticks` 1 ms ticks, one compute value each, rotating as the loop does.
    fn run_ticks(timing: &mut RunTiming, ticks: u64) {
        for tick in 0..ticks {
            timing.record(Metric::Compute, 10_000 + tick);
            timing.counters_mut().ticks += 1;
            timing.maybe_rotate(tick * TICK_NS);
            // The writer gets its time to give the spare back, as it does between real ticks.
            if tick % 1_000 == 999 {
                std::thread::sleep(std::time::Duration::from_millis(20));
            }
        }
    }

    #[test]
    fn every_recorded_value_reaches_both_the_total_and_the_interval_logs() {
        let scratch = Scratch::new("every-value");
        let mut timing = RunTiming::new(INTERVAL_NS, scratch.files()).unwrap();
        timing.start(RUN, 0);
        run_ticks(&mut timing, 2_500);
        let finished = timing.finish(2_500 * TICK_NS);
        assert_eq!(finished.totals[Metric::Compute as usize].len(), 2_500);
        assert_eq!(finished.intervals, 3);
        assert_eq!(read_hlog(&scratch.hlog(Metric::Compute)), (3, 2_500));
    }

    #[test]
    fn intervals_are_on_disk_before_the_run_ends() {
        let scratch = Scratch::new("on-disk");
        let mut timing = RunTiming::new(INTERVAL_NS, scratch.files()).unwrap();
        timing.start(RUN, 0);
        run_ticks(&mut timing, 3_500);
        let dir = report::run_dir(&scratch.0, RUN);
        let read_json = |name: &str| -> serde_json::Value {
            std::fs::read_to_string(dir.join(name))
                .ok()
                .and_then(|text| serde_json::from_str(&text).ok())
                .unwrap_or_default()
        };
        // The writer appends an interval, then rewrites the summaries, summary.json last.
        let started = std::time::Instant::now();
        while read_json("summary.json")["ticks"] != 3_001 {
            assert!(
                started.elapsed() < WRITER_WAIT,
                "the third interval never reached the disk"
            );
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        assert_eq!(read_hlog(&scratch.hlog(Metric::Compute)), (3, 3_001));
        assert_eq!(
            read_json("timing.json")["histograms"]["compute_ns"]["count"],
            3_001
        );
        let summary = read_json("summary.json");
        assert!(
            summary["end"].is_null(),
            "the run is still going: {summary}"
        );
        assert_eq!(summary["ticks"], 3_001);
        drop(timing.finish(3_500 * TICK_NS));
    }

    #[test]
    fn the_hlog_header_is_the_one_hdrhistogram_writes() {
        let scratch = Scratch::new("header");
        let mut timing = RunTiming::new(INTERVAL_NS, scratch.files()).unwrap();
        timing.start(RUN, 0);
        drop(timing.finish(TICK_NS));
        let text = std::fs::read_to_string(scratch.hlog(Metric::WakeLatency)).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "#[Histogram log format version 1.3]");
        assert!(lines[2].starts_with("#[StartTime: "), "{text}");
        assert!(lines[3].starts_with("#[BaseTime: "), "{text}");
        assert_eq!(lines[4], files::HLOG_LEGEND);
        assert!(lines[5].starts_with("0.000,0.001,0.000,"), "{text}");
    }

    #[test]
    fn values_beyond_the_bounds_saturate_instead_of_failing() {
        let scratch = Scratch::new("saturate");
        let mut timing = RunTiming::new(INTERVAL_NS, scratch.files()).unwrap();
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
