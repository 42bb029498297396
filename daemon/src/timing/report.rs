//! What a run's timing looks like on disk.
//!
//! Per run, in `{output_dir}/run-{run_id}/`, created when the run starts:
//! * `{metric}.hlog`: HdrHistogram V2 interval log (one interval per `interval_s`), readable
//!   by HdrHistogram's `HistogramLogProcessor` and by the `hdrhistogram` crate, appended to
//!   after every interval ([`super::files`]);
//! * `{metric}.hgrm`: the percentile table of the run so far, in the format of HdrHistogram's
//!   `outputPercentileDistribution` (values in ns, 5 ticks per half distance);
//! * `timing.json`: per metric `count, min, p50, p90, p99, p999, p9999, max` (ns) and the run's
//!   counters (`missed_deadlines`, `stale_ticks`, ...), so far.
//!
//! The `.hgrm` files and `timing.json` are rewritten whole after every interval and once more
//! when the run ends; `summary.json` (`end: null` until then) says whether the run is over.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use hdrhistogram::Histogram;
use serde::Serialize;

use super::{HistogramSet, Metric, RunCounters};

/// Percentiles of one histogram, ns. An empty histogram has count 0 and all values 0.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct HistogramSummary {
    pub count: u64,
    pub min: u64,
    pub p50: u64,
    pub p90: u64,
    pub p99: u64,
    pub p999: u64,
    pub p9999: u64,
    pub max: u64,
    pub mean: f64,
}

impl HistogramSummary {
    pub fn of(h: &Histogram<u64>) -> Self {
        if h.is_empty() {
            return Self::default();
        }
        Self {
            count: h.len(),
            min: h.min(),
            p50: h.value_at_quantile(0.5),
            p90: h.value_at_quantile(0.9),
            p99: h.value_at_quantile(0.99),
            p999: h.value_at_quantile(0.999),
            p9999: h.value_at_quantile(0.9999),
            max: h.max(),
            mean: h.mean(),
        }
    }
}

/// The content of `timing.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TimingSummary {
    #[serde(flatten)]
    pub counters: RunCounters,
    /// Keyed by [`Metric::name`].
    pub histograms: std::collections::BTreeMap<&'static str, HistogramSummary>,
}

impl TimingSummary {
    pub fn new(totals: &[Histogram<u64>; Metric::COUNT], counters: RunCounters) -> Self {
        Self {
            counters,
            histograms: Metric::ALL
                .iter()
                .map(|&m| (m.name(), HistogramSummary::of(&totals[m as usize])))
                .collect(),
        }
    }

    pub fn histogram(&self, metric: Metric) -> HistogramSummary {
        self.histograms
            .get(metric.name())
            .copied()
            .unwrap_or_default()
    }
}

/// HdrHistogram's `outputPercentileDistribution(out, 5, 1.0)`: the percentile table with
/// values in the histogram's unit (ns here).
pub fn percentile_distribution(h: &Histogram<u64>) -> String {
    let digits = usize::from(h.sigfig());
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:>12} {:>14} {:>10} {:>14}\n",
        "Value", "Percentile", "TotalCount", "1/(1-Percentile)"
    );
    let mut total = 0_u64;
    if !h.is_empty() {
        for v in h.iter_quantiles(5) {
            total += v.count_since_last_iteration();
            let value = v.value_iterated_to() as f64;
            let quantile = v.quantile_iterated_to();
            if quantile < 1.0 {
                let _ = writeln!(
                    out,
                    "{value:>12.digits$} {quantile:2.12} {total:>10} {:>14.2}",
                    1.0 / (1.0 - quantile)
                );
            } else {
                let _ = writeln!(out, "{value:>12.digits$} {quantile:2.12} {total:>10}");
            }
        }
    }
    let mean = if h.is_empty() { 0.0 } else { h.mean() };
    let stdev = if h.is_empty() { 0.0 } else { h.stdev() };
    let _ = writeln!(
        out,
        "#[Mean    = {mean:>12.digits$}, StdDeviation   = {stdev:>12.digits$}]"
    );
    let _ = writeln!(
        out,
        "#[Max     = {:>12.digits$}, Total count    = {:>12}]",
        h.max() as f64,
        h.len()
    );
    let sub_buckets = (2 * 10_u64.pow(u32::from(h.sigfig()))).next_power_of_two();
    let _ = writeln!(
        out,
        "#[Buckets = {:>12}, SubBuckets     = {:>12}]",
        h.buckets(),
        sub_buckets
    );
    out
}

/// The folder of run `run_id` under `output_dir`.
pub fn run_dir(output_dir: &Path, run_id: u64) -> PathBuf {
    output_dir.join(format!("run-{run_id}"))
}

/// What a file written whole must survive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Durability {
    /// The process being killed: renamed into place, not synced (the rewrites after each
    /// interval; the page cache outlives the process).
    ProcessCrash,
    /// The machine going down as well: synced before the rename (the files at the run's end).
    PowerLoss,
}

/// `path` gets `bytes` whole or not at all: written to `path.tmp`, synced if asked, renamed.
pub fn write_atomically(path: &Path, bytes: &[u8], durability: Durability) -> std::io::Result<()> {
    use std::io::Write as _;
    let tmp = path.with_extension("tmp");
    let mut out = std::fs::File::create(&tmp)?;
    out.write_all(bytes)?;
    if durability == Durability::PowerLoss {
        out.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}

/// Writes the run's `.hgrm` files and `timing.json` into `dir` (which exists), each whole.
pub fn write_timing_files(
    dir: &Path,
    run_id: u64,
    mode: &str,
    totals: &HistogramSet,
    summary: &TimingSummary,
    durability: Durability,
) -> std::io::Result<()> {
    for metric in Metric::ALL {
        write_atomically(
            &dir.join(format!("{}.hgrm", metric.name())),
            percentile_distribution(&totals[metric as usize]).as_bytes(),
            durability,
        )?;
    }
    #[derive(Serialize)]
    struct TimingFile<'a> {
        run_id: u64,
        mode: &'a str,
        #[serde(flatten)]
        summary: &'a TimingSummary,
    }
    let json = serde_json::to_string_pretty(&TimingFile {
        run_id,
        mode,
        summary,
    })
    .map_err(std::io::Error::other)?;
    write_atomically(
        &dir.join("timing.json"),
        (json + "\n").as_bytes(),
        durability,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_percentile_table_ends_with_the_java_footer_and_counts_every_value() {
        let mut h = super::super::new_histogram();
        for v in 1..=1000_u64 {
            h.record(v * 1000).unwrap();
        }
        let table = percentile_distribution(&h);
        let lines: Vec<&str> = table.lines().collect();
        assert!(lines[0].trim_start().starts_with("Value"));
        assert!(lines[1].is_empty());
        let last_row = lines[lines.len() - 4];
        let columns: Vec<&str> = last_row.split_whitespace().collect();
        assert_eq!(columns.len(), 3, "the 100% row has no 1/(1-p) column");
        assert_eq!(columns[1], "1.000000000000");
        assert_eq!(columns[2], "1000");
        assert!(lines[lines.len() - 1].contains("SubBuckets     =         2048"));
    }

    #[test]
    fn an_empty_histogram_summarises_to_zeros() {
        let h = super::super::new_histogram();
        assert_eq!(HistogramSummary::of(&h), HistogramSummary::default());
    }
}
