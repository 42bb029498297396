//! The reference timer baseline: `cyclictest` from rt-tests, when it is installed, run with the
//! same priority, core and period as our own loop, its histogram parsed back into ours.

use std::process::Command;
use std::time::Duration;

use hdrhistogram::Histogram;

use super::figure::{latency_histogram, HIGHEST_TRACKABLE_NS};

/// Histogram range, us: cyclictest counts anything above in "overflows" only.
pub const HISTOGRAM_BUCKETS_US: u32 = 20_000;
const NS_PER_US: u64 = 1_000;

/// Why cyclictest's output could not be used.
#[derive(Debug, thiserror::Error)]
pub enum CyclictestError {
    #[error("running cyclictest failed: {0}")]
    Spawn(#[from] std::io::Error),
    #[error("cyclictest exited with {status}: {stderr}")]
    Failed { status: String, stderr: String },
    #[error("cyclictest output line {line}: {problem}: {text:?}")]
    Parse {
        line: usize,
        problem: &'static str,
        text: String,
    },
    #[error("cyclictest output has no histogram (no `# Max Latencies` line)")]
    NoHistogram,
}

/// Whether `cyclictest` is on `PATH`.
pub fn is_installed() -> bool {
    Command::new("cyclictest").arg("--help").output().is_ok()
}

/// `cyclictest -m -p<priority> -i1000 -q -h<buckets> -D<secs> -t1 [-a<cpu>]`, parsed.
pub fn run(
    priority: u8,
    cpu: Option<usize>,
    duration: Duration,
) -> Result<Histogram<u64>, CyclictestError> {
    let mut command = Command::new("cyclictest");
    command.args([
        "-m".to_owned(),
        format!("-p{priority}"),
        "-i1000".to_owned(),
        "-q".to_owned(),
        format!("-h{HISTOGRAM_BUCKETS_US}"),
        format!("-D{}", duration.as_secs().max(1)),
        "-t1".to_owned(),
    ]);
    if let Some(cpu) = cpu {
        command.arg(format!("-a{cpu}"));
    }
    let output = command.output()?;
    if !output.status.success() {
        return Err(CyclictestError::Failed {
            status: output.status.to_string(),
            stderr: String::from_utf8_lossy(&output.stderr).trim().to_owned(),
        });
    }
    parse_histogram(&String::from_utf8_lossy(&output.stdout))
}

/// Parses cyclictest's `-h` output (one thread): `latency_us count` lines, then
/// `# Max Latencies` and `# Histogram Overflows`. Overflowed samples are recorded at the
/// reported maximum, an upper bound: the tail can only look worse than it was, never better.
pub fn parse_histogram(output: &str) -> Result<Histogram<u64>, CyclictestError> {
    let mut histogram = latency_histogram();
    let mut max_us = None;
    let mut overflows = 0u64;
    let parse_error = |line: usize, problem, text: &str| CyclictestError::Parse {
        line: line + 1,
        problem,
        text: text.to_owned(),
    };
    for (index, text) in output.lines().enumerate() {
        let text = text.trim();
        if let Some(comment) = text.strip_prefix('#') {
            let field = |name: &str| {
                comment
                    .trim()
                    .strip_prefix(name)
                    .map(|rest| rest.trim().trim_start_matches(':').trim())
            };
            if let Some(value) = field("Max Latencies") {
                max_us =
                    Some(first_number(value).ok_or_else(|| {
                        parse_error(index, "maximum latency is not a number", text)
                    })?);
            } else if let Some(value) = field("Histogram Overflows") {
                overflows = first_number(value)
                    .ok_or_else(|| parse_error(index, "overflow count is not a number", text))?;
            }
            continue;
        }
        if text.is_empty() {
            continue;
        }
        let mut columns = text.split_whitespace();
        let (Some(latency), Some(count)) = (columns.next(), columns.next()) else {
            return Err(parse_error(index, "expected `latency_us count`", text));
        };
        let latency_us: u64 = latency
            .parse()
            .map_err(|_| parse_error(index, "latency is not a number", text))?;
        let count: u64 = count
            .parse()
            .map_err(|_| parse_error(index, "count is not a number", text))?;
        if count > 0 {
            record_us(&mut histogram, latency_us, count);
        }
    }
    let max_us = max_us.ok_or(CyclictestError::NoHistogram)?;
    if overflows > 0 {
        record_us(&mut histogram, max_us, overflows);
    }
    Ok(histogram)
}

fn first_number(text: &str) -> Option<u64> {
    text.split_whitespace().next()?.parse().ok()
}

/// A cyclictest bucket `b` holds latencies in `[b, b+1)` us; 0 us becomes the lowest
/// discernible value.
fn record_us(histogram: &mut Histogram<u64>, latency_us: u64, count: u64) {
    let value_ns = (latency_us * NS_PER_US).clamp(1, HIGHEST_TRACKABLE_NS);
    histogram.saturating_record_n(value_ns, count);
}
