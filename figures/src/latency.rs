//! The latency percentile plot of one run: each timing figure against percentile on the usual
//! HdrHistogram axis, `-log10(1 - p)`, so p50, p90, p99, p99.9 are evenly spaced.

use hdrhistogram::Histogram;

use super::{Figure, Panel, Series};
use auvms_eval::timing::TimingHistograms;
use plotters::style::RGBColor;

/// Deepest percentile drawn: 1 - 10^-DEPTH.
const DEPTH: f64 = 5.0;
const STEPS: usize = 200;

/// Labels the whole decades only (p0, p90, p99, ...): the axis is `-log10(1 - p)`.
fn percentile_label(x: f64) -> String {
    if (x - x.round()).abs() > 1e-6 || x < -1e-6 {
        return String::new();
    }
    let x = x.round();
    let p = 100.0 * (1.0 - 10f64.powf(-x));
    if p >= 99.0 {
        format!("p{p:.3}")
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    } else {
        format!("p{p:.0}")
    }
}

fn percentile_series(label: &str, color: RGBColor, h: &Histogram<u64>) -> Option<Series> {
    if h.is_empty() {
        return None;
    }
    // Stop at the deepest percentile the sample size resolves.
    let depth = DEPTH.min((h.len() as f64).log10());
    let points = (0..=STEPS).map(|i| {
        let x = depth * i as f64 / STEPS as f64;
        let q = 1.0 - 10f64.powf(-x);
        (x, h.value_at_quantile(q) as f64 / 1e3)
    });
    Some(Series::new(
        label,
        color,
        points.collect::<Vec<_>>().into_iter(),
    ))
}

/// The latency figure of `controller`'s run.
pub fn latency_figure(
    controller: &str,
    mode: &str,
    h: &TimingHistograms,
    include_wake: bool,
) -> Figure {
    let mut series = Vec::new();
    if include_wake {
        series.extend(percentile_series(
            "wake-up latency",
            RGBColor(214, 39, 40),
            &h.wake_latency_ns,
        ));
    }
    series.extend(percentile_series(
        "round trip",
        RGBColor(31, 119, 180),
        &h.round_trip_ns,
    ));
    series.extend(percentile_series(
        "compute",
        RGBColor(44, 160, 44),
        &h.compute_ns,
    ));
    Figure {
        file_stem: format!("latency_{}", auvms_eval::selection::file_stem(controller)),
        title: format!("{controller} - timing percentiles ({mode} mode)"),
        x_label: "percentile".into(),
        rows: 1,
        cols: 1,
        panels: vec![Panel {
            y_label: "time (us)".into(),
            series,
        }],
        log_y: true,
        x_tick_label: Some(percentile_label),
    }
}
