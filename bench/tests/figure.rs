//! A figure's percentiles, its saturating record and its ratios to a baseline.

use auvms_bench::figure::{latency_histogram, record, Percentiles, Ratios, HIGHEST_TRACKABLE_NS};

const MICROSECOND_NS: u64 = 1_000;

#[test]
fn percentiles_of_a_uniform_ramp_fall_on_their_ranks() {
    let mut histogram = latency_histogram();
    for us in 1..=1000 {
        record(&mut histogram, us * MICROSECOND_NS);
    }
    let p = Percentiles::of(&histogram);
    let close = |value: u64, expected_us: u64| {
        let expected = expected_us * MICROSECOND_NS;
        value.abs_diff(expected) <= expected / 500
    };
    assert_eq!(p.count, 1000);
    assert!(close(p.p50, 500), "p50 {}", p.p50);
    assert!(close(p.p99, 990), "p99 {}", p.p99);
    assert!(close(p.p999, 999), "p99.9 {}", p.p999);
    assert!(close(p.max, 1000), "max {}", p.max);
}

#[test]
fn a_sample_beyond_the_range_saturates_instead_of_being_lost() {
    let mut histogram = latency_histogram();
    record(&mut histogram, u64::MAX);
    record(&mut histogram, 0);
    assert_eq!(histogram.len(), 2);
    assert!(histogram.max() >= HIGHEST_TRACKABLE_NS);
    assert_eq!(histogram.min(), 1);
}

#[test]
fn ratios_divide_each_percentile_by_the_baselines() {
    let base = Percentiles {
        count: 1,
        p50: 10,
        p99: 20,
        p999: 40,
        max: 80,
    };
    let figure = Percentiles {
        p50: 15,
        p99: 20,
        p999: 20,
        max: 160,
        ..base
    };
    let r = Ratios::between(&figure, &base);
    assert_eq!((r.p50, r.p99, r.p999, r.max), (1.5, 1.0, 0.5, 2.0));
}
