//! A run's files while it goes: `.hlog` interval logs appended interval by interval, and the
//! summaries (`.hgrm`, `timing.json`, `summary.json`) rewritten whole after each interval.
//!
//! Used by the writer thread only ([`super::collector`]), never by the loop. Each interval is
//! one line per `.hlog`, formatted in memory and appended with a single `write(2)`, so a
//! process killed at any moment leaves logs that end on a complete interval (at worst the one
//! it was in is missing). The summaries are written to a temporary file and renamed over the
//! old one, so a reader sees either the previous interval's or this one's, never half a file.

use std::fs::File;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::Duration;

use auvms_runtime::LoopMode;
use hdrhistogram::serialization::interval_log::{
    IntervalLogIterator, IntervalLogWriterBuilder, LogEntry,
};
use hdrhistogram::serialization::{Deserializer, V2DeflateSerializer};
use hdrhistogram::Histogram;

use super::report::{self, Durability, TimingSummary};
use super::{new_histogram, HistogramSet, IntervalBatch, Metric, RunCounters, RunFiles, RunStart};

/// The `.hlog` column legend line, as HdrHistogram's `HistogramLogWriter.outputLegend` writes it.
pub const HLOG_LEGEND: &str =
    "\"StartTimestamp\",\"Interval_Length\",\"Interval_Max\",\"Interval_Compressed_Histogram\"";

/// The open files of a run in progress.
pub struct OpenRun {
    dir: PathBuf,
    run_id: u64,
    mode: LoopMode,
    /// `CLOCK_MONOTONIC` of the run start: interval timestamps are seconds since it.
    base_ns: u64,
    /// One per metric, in [`Metric::ALL`] order, appended to.
    hlogs: Vec<File>,
    serializer: V2DeflateSerializer,
    /// One interval line, reused.
    line: Vec<u8>,
    /// An error was logged already; later ones are not.
    failed: bool,
}

impl OpenRun {
    /// Creates `{output_dir}/run-{run_id}/` afresh, writes the `.hlog` headers and a
    /// `summary.json` saying the run is in progress.
    pub fn create(files: &RunFiles, start: RunStart) -> std::io::Result<Self> {
        let dir = report::run_dir(&files.output_dir, start.run_id);
        if dir.exists() {
            std::fs::remove_dir_all(&dir)?;
        }
        std::fs::create_dir_all(&dir)?;
        let mut line = Vec::with_capacity(4096);
        let mut serializer = V2DeflateSerializer::new();
        let mut hlogs = Vec::with_capacity(Metric::COUNT);
        for metric in Metric::ALL {
            let mut file = File::create(dir.join(hlog_name(metric)))?;
            line.clear();
            IntervalLogWriterBuilder::new()
                .add_comment("[Histogram log format version 1.3]")
                .add_comment(&format!(
                    "auvms-controller {} (ns), run {}; untagged intervals, timestamps in s since BaseTime (the run start)",
                    metric.name(),
                    start.run_id
                ))
                .with_start_time(start.wall)
                .with_base_time(start.wall)
                .with_max_value_divisor(1.0)
                .begin_log_with(&mut line, &mut serializer)?;
            line.extend_from_slice(HLOG_LEGEND.as_bytes());
            line.push(b'\n');
            file.write_all(&line)?;
            hlogs.push(file);
        }
        super::summary::write_in_progress(&dir, start.run_id, files.mode, &RunCounters::default())?;
        Ok(Self {
            dir,
            run_id: start.run_id,
            mode: files.mode,
            base_ns: start.start_ns,
            hlogs,
            serializer,
            line,
            failed: false,
        })
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Appends `batch` to the `.hlog` files, one line each, each written at once.
    pub fn append_interval(&mut self, batch: &IntervalBatch) {
        let start = Duration::from_nanos(batch.start_ns.saturating_sub(self.base_ns));
        let span = Duration::from_nanos(batch.end_ns.saturating_sub(batch.start_ns));
        for (i, histogram) in batch.histograms.iter().enumerate() {
            self.line.clear();
            // Without comments or times the builder writes no header: only the interval line.
            let written = IntervalLogWriterBuilder::new()
                .with_max_value_divisor(1.0)
                .begin_log_with(&mut self.line, &mut self.serializer)
                .and_then(|mut log| {
                    log.write_histogram(histogram, start, span, None)
                        .map_err(|e| std::io::Error::other(e.to_string()))
                })
                .and_then(|()| self.hlogs[i].write_all(&self.line));
            if let Err(e) = written {
                self.report(&format!("{}.hlog", Metric::ALL[i].name()), &e);
            }
        }
    }

    /// Rewrites the `.hgrm` files, `timing.json` and `summary.json` from the totals so far.
    pub fn rewrite_summaries(&mut self, totals: &HistogramSet, counters: RunCounters) {
        let summary = TimingSummary::new(totals, counters);
        let written = report::write_timing_files(
            &self.dir,
            self.run_id,
            self.mode.name(),
            totals,
            &summary,
            Durability::ProcessCrash,
        )
        .and_then(|()| {
            super::summary::write_in_progress(&self.dir, self.run_id, self.mode, &counters)
        });
        if let Err(e) = written {
            self.report("the summaries", &e);
        }
    }

    fn report(&mut self, what: &str, e: &std::io::Error) {
        if !self.failed {
            self.failed = true;
            tracing::error!(
                "run {}: cannot write {what} in {}: {e} (further errors of this run are not logged)",
                self.run_id,
                self.dir.display()
            );
        }
    }
}

/// `{metric}.hlog`.
pub fn hlog_name(metric: Metric) -> String {
    format!("{}.hlog", metric.name())
}

/// Why an `.hlog` could not be read back.
#[derive(Debug, thiserror::Error)]
pub enum ReadLogError {
    #[error("reading {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: not an HdrHistogram interval log: {problem}")]
    Bad { path: PathBuf, problem: String },
}

/// The sum of every interval of an HdrHistogram V2 interval log (`.hlog`), such as the ones
/// written here, in a histogram of this module's bounds.
pub fn read_interval_log(path: &Path) -> Result<Histogram<u64>, ReadLogError> {
    use base64::Engine as _;
    let bad = |problem: String| ReadLogError::Bad {
        path: path.to_owned(),
        problem,
    };
    let text = std::fs::read(path).map_err(|source| ReadLogError::Io {
        path: path.to_owned(),
        source,
    })?;
    let mut total = new_histogram();
    let mut deserializer = Deserializer::new();
    for entry in IntervalLogIterator::new(&text) {
        let entry = entry.map_err(|e| bad(format!("{e:?}")))?;
        if let LogEntry::Interval(interval) = entry {
            let bytes = base64::engine::general_purpose::STANDARD
                .decode(interval.encoded_histogram())
                .map_err(|e| bad(e.to_string()))?;
            let histogram: Histogram<u64> = deserializer
                .deserialize(&mut bytes.as_slice())
                .map_err(|e| bad(format!("{e:?}")))?;
            total.add(&histogram).map_err(|e| bad(format!("{e:?}")))?;
        }
    }
    Ok(total)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hdrhistogram::serialization::interval_log::Tag;

    #[test]
    fn an_interval_log_reads_back_as_the_sum_of_its_intervals() {
        let mut first = new_histogram();
        let mut second = new_histogram();
        first.record(10_000).unwrap();
        second.record_n(20_000, 3).unwrap();
        let mut text = Vec::new();
        let mut serializer = V2DeflateSerializer::new();
        {
            let mut writer = IntervalLogWriterBuilder::new()
                .begin_log_with(&mut text, &mut serializer)
                .unwrap();
            for (start, h) in [(0.0, &first), (1.0, &second)] {
                writer
                    .write_histogram(
                        h,
                        Duration::from_secs_f64(start),
                        Duration::from_secs(1),
                        Tag::new("wake"),
                    )
                    .unwrap();
            }
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("wake.hlog");
        std::fs::write(&path, text).unwrap();
        let total = read_interval_log(&path).unwrap();
        assert_eq!(total.len(), 4);
        assert_eq!(total.count_at(20_000), 3);
    }

    #[test]
    fn a_file_that_is_not_an_interval_log_is_refused_with_its_name() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("garbage.hlog");
        std::fs::write(&path, "0.0,1.0,2.0,not-base64!\n").unwrap();
        let error = read_interval_log(&path).unwrap_err();
        assert!(error.to_string().contains("garbage.hlog"), "{error}");
    }
}
