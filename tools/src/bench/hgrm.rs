//! Percentile tables in the `.hgrm` format HdrHistogram's `outputPercentileDistribution`
//! prints, so that the standard HdrHistogram plotters read them. Values in microseconds.
//!
//! The daemon writes the same format for its own timing; once its writer is public, this file
//! should be replaced by it.

use std::fmt::Write;

use hdrhistogram::Histogram;

/// Nanoseconds per printed unit (microseconds).
const SCALING_RATIO: f64 = 1_000.0;
/// Percentile steps per halving of the remaining distance to 100 %, HdrHistogram's default.
const TICKS_PER_HALF_DISTANCE: u32 = 5;

/// The `.hgrm` text of `histogram` (ns samples).
pub fn percentile_distribution(histogram: &Histogram<u64>) -> String {
    let digits = usize::from(histogram.sigfig());
    let mut out = String::new();
    // Writing into a String cannot fail.
    let _ = writeln!(
        out,
        "{:>12} {:>14} {:>10} {:>14}\n",
        "Value", "Percentile", "TotalCount", "1/(1-Percentile)"
    );
    let mut total = 0u64;
    for step in histogram.iter_quantiles(TICKS_PER_HALF_DISTANCE) {
        total += step.count_since_last_iteration();
        let value = step.value_iterated_to() as f64 / SCALING_RATIO;
        let quantile = step.quantile_iterated_to();
        if quantile < 1.0 {
            let _ = writeln!(
                out,
                "{value:12.digits$} {quantile:2.12} {total:10} {:14.2}",
                1.0 / (1.0 - quantile)
            );
        } else {
            let _ = writeln!(out, "{value:12.digits$} {quantile:2.12} {total:10}");
        }
    }
    let mean = histogram.mean() / SCALING_RATIO;
    let stdev = histogram.stdev() / SCALING_RATIO;
    let max = histogram.max() as f64 / SCALING_RATIO;
    let _ = writeln!(
        out,
        "#[Mean    = {mean:12.digits$}, StdDeviation   = {stdev:12.digits$}]"
    );
    let _ = writeln!(
        out,
        "#[Max     = {max:12.digits$}, Total count    = {:12}]",
        histogram.len()
    );
    let _ = writeln!(
        out,
        "#[Buckets = {:12}, SubBuckets     = {:12}]",
        histogram.buckets(),
        sub_bucket_count(histogram.sigfig())
    );
    out
}

/// HdrHistogram's sub-bucket count for a precision: the power of two that resolves
/// `2 * 10^digits` values.
fn sub_bucket_count(significant_digits: u8) -> u64 {
    let largest = 2 * 10u64.pow(u32::from(significant_digits));
    largest.next_power_of_two()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::figure::{latency_histogram, record};

    #[test]
    fn the_table_ends_at_the_maximum_with_the_total_count() {
        let mut histogram = latency_histogram();
        for ns in [10_000, 20_000, 30_000, 1_000_000] {
            record(&mut histogram, ns);
        }
        let text = percentile_distribution(&histogram);
        let rows: Vec<&str> = text
            .lines()
            .filter(|l| !l.is_empty() && !l.starts_with('#') && !l.contains("Value"))
            .collect();
        let last: Vec<&str> = rows.last().unwrap().split_whitespace().collect();
        assert_eq!(last.len(), 3, "the 100 % line has no 1/(1-p) column");
        assert!((last[0].parse::<f64>().unwrap() - 1000.0).abs() < 1.0);
        assert_eq!(last[1], "1.000000000000");
        assert_eq!(last[2], "4");
        assert!(text.contains("SubBuckets     =         2048"));
    }
}
