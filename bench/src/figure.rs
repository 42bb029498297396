//! One measured figure: its histogram, its percentiles, and its ratio to a baseline.

use hdrhistogram::Histogram;
use serde::Serialize;

pub use auvms_eval::timing::Percentiles;

pub use auvms_daemon::timing::{new_histogram as latency_histogram, HIGHEST_TRACKABLE_NS};

/// Records a sample, clamped into the histogram's range (0 becomes 1 ns, the lowest
/// discernible value).
pub fn record(histogram: &mut Histogram<u64>, value_ns: u64) {
    histogram.saturating_record(value_ns.max(1));
}

/// Each percentile of a figure divided by the same percentile of its baseline.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Ratios {
    pub p50: f64,
    pub p99: f64,
    pub p999: f64,
    pub max: f64,
}

impl Ratios {
    pub fn between(figure: &Percentiles, baseline: &Percentiles) -> Self {
        // Percentiles of a non-empty histogram are at least 1 ns, so no division by zero.
        let ratio = |a: u64, b: u64| a as f64 / b.max(1) as f64;
        Self {
            p50: ratio(figure.p50, baseline.p50),
            p99: ratio(figure.p99, baseline.p99),
            p999: ratio(figure.p999, baseline.p999),
            max: ratio(figure.max, baseline.max),
        }
    }
}

/// What a figure measures, for grouping in the table and the plot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// Wake-up latency of a periodic timer loop (actual wake minus deadline).
    WakeLatency,
    /// Message out to answer back.
    RoundTrip,
    /// CPU time of one in-process computation step.
    Compute,
}

/// One row of the table.
#[derive(Debug, Clone)]
pub struct Figure {
    /// Stable identifier, also the `.hgrm` file name (`timer`, `ipc_event`, ...).
    pub id: String,
    /// Human-readable name for the table and plot legend.
    pub label: String,
    pub kind: Kind,
    /// Measured with the CPU hog running on the other core.
    pub under_load: bool,
    pub histogram: Histogram<u64>,
    /// `id` of the figure this one is compared with.
    pub baseline: Option<String>,
}

impl Figure {
    pub fn new(id: &str, label: &str, kind: Kind, histogram: Histogram<u64>) -> Self {
        Self {
            id: id.to_owned(),
            label: label.to_owned(),
            kind,
            under_load: false,
            histogram,
            baseline: None,
        }
    }

    pub fn compared_with(mut self, baseline_id: &str) -> Self {
        self.baseline = Some(baseline_id.to_owned());
        self
    }

    pub fn percentiles(&self) -> Percentiles {
        Percentiles::of(&self.histogram)
    }
}
