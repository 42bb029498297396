//! Percentile plots: their axis labels, their points, the files written, empty input refused.

use auvms_figures::plot::percentile::{
    percentile_label, percentile_points, write_png, write_svg, Curve, PlotError,
};
use hdrhistogram::Histogram;

const SAMPLES: u64 = 10_000;

fn ramp() -> Histogram<u64> {
    let mut h = Histogram::new_with_bounds(1, 10_000_000_000, 3).unwrap();
    for us in 1..=SAMPLES {
        h.record(us * 1_000).unwrap();
    }
    h
}

#[test]
fn percentile_labels_read_as_nines() {
    assert_eq!(percentile_label(1.0), "0%");
    assert_eq!(percentile_label(10.0), "90%");
    assert_eq!(percentile_label(100.0), "99%");
    assert_eq!(percentile_label(1000.0), "99.9%");
    assert_eq!(percentile_label(100_000.0), "99.999%");
}

#[test]
fn points_rise_with_the_percentile_and_end_at_the_maximum() {
    let points = percentile_points(&ramp());
    assert!(points
        .windows(2)
        .all(|w| w[0].0 <= w[1].0 && w[0].1 <= w[1].1));
    let (x, y) = *points.last().unwrap();
    assert_eq!(x, SAMPLES as f64);
    assert!((y - SAMPLES as f64).abs() / (SAMPLES as f64) < 1e-3);
}

#[test]
fn a_png_and_an_svg_are_written() {
    let dir = tempfile::tempdir().unwrap();
    let histogram = ramp();
    let curves = [Curve {
        label: "ramp",
        histogram: &histogram,
    }];
    let png = dir.path().join("p.png");
    let svg = dir.path().join("p.svg");
    write_png(&png, "ramp", &curves).unwrap();
    write_svg(&svg, "ramp", &curves).unwrap();
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);
    assert!(std::fs::read_to_string(&svg).unwrap().contains("ramp"));
}

#[test]
fn empty_histograms_are_refused() {
    let empty = Histogram::<u64>::new(3).unwrap();
    let curves = [Curve {
        label: "none",
        histogram: &empty,
    }];
    let dir = tempfile::tempdir().unwrap();
    let error = write_svg(&dir.path().join("e.svg"), "t", &curves).unwrap_err();
    assert!(matches!(error, PlotError::Empty), "{error}");
}
