//! Reading `cyclictest`'s histogram output.

use auvms_bench::cyclictest::{parse_histogram, CyclictestError};

/// The output's unit, us, in the histogram's, ns.
const NS_PER_US: u64 = 1_000;

/// Trimmed output of `cyclictest -m -p80 -i1000 -q -h50 -D2 -t1 -a1` on this machine.
const OUTPUT: &str = "\
# /dev/cpu_dma_latency set to 0us
# Histogram
000000 000000
000012 000003
000013 000005
000049 000002
# Total: 000000012
# Min Latencies: 00012
# Avg Latencies: 00035
# Max Latencies: 10159
# Histogram Overflows: 00002
# Histogram Overflow at cycle number:
# Thread 0: 00226 00245
";

#[test]
fn every_bucket_and_overflow_is_counted() {
    let histogram = parse_histogram(OUTPUT).unwrap();
    assert_eq!(histogram.len(), 3 + 5 + 2 + 2);
    assert_eq!(histogram.min(), histogram.lowest_equivalent(12 * NS_PER_US));
}

#[test]
fn overflowed_samples_are_recorded_at_the_reported_maximum() {
    let histogram = parse_histogram(OUTPUT).unwrap();
    assert!(histogram.equivalent(histogram.max(), 10_159 * NS_PER_US));
    assert_eq!(histogram.count_at(10_159 * NS_PER_US), 2);
}

#[test]
fn output_without_a_histogram_is_refused() {
    let error = parse_histogram("T: 0 ( 1234) P:80 I:1000 C: 10 Min: 3\n").unwrap_err();
    assert!(
        matches!(error, CyclictestError::Parse { line: 1, .. }),
        "{error}"
    );
    assert!(matches!(
        parse_histogram("# Histogram\n").unwrap_err(),
        CyclictestError::NoHistogram
    ));
}

#[test]
fn a_garbled_bucket_line_names_its_line_number() {
    let garbled = OUTPUT.replace("000013 000005", "000013 five");
    let error = parse_histogram(&garbled).unwrap_err();
    assert!(error.to_string().contains("line 5"), "{error}");
}
