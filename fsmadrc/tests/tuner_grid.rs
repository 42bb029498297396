//! The tuner's hot path against its generic reference and the plain sampled Mamdani inference
//! on a dense grid of inputs, clamping included.

use fsmadrc::FuzzyTuner;
use fsmadrc::TunerRanges;

/// Grid points per input axis, over 1.2 times each input range (the outer tenth on each side
/// exercises the clamping).
const GRID: usize = 1201;
/// A coarser grid for the sampled reference, which costs about 50,000 operations a point.
const SAMPLED_GRID: usize = 151;
const REFERENCE_POINTS: usize = 1001;

fn grid(n: usize, half_range: f64) -> impl Iterator<Item = f64> + Clone {
    (0..n).map(move |i| -1.2 * half_range + 2.4 * half_range * i as f64 / (n - 1) as f64)
}

#[test]
fn the_tuner_equals_its_generic_reference_bit_for_bit_on_a_dense_grid() {
    let ranges = TunerRanges::default();
    let tuner = FuzzyTuner::default();
    let mut worst = (0.0_f64, 0.0_f64);
    for e in grid(GRID, ranges.e_max) {
        for e_dot in grid(GRID, ranges.e_dot_max) {
            let fast = tuner.tune(e, e_dot);
            let reference = tuner.tune_reference(e, e_dot);
            worst.0 = worst.0.max((fast.k - reference.k).abs());
            worst.1 = worst.1.max((fast.w_o - reference.w_o).abs());
        }
    }
    // The set centres (where the sets' peaks and the cells' edges are) on their own.
    for i in 0..7 {
        for j in 0..7 {
            let (e, _) = tuner.input_centres(i);
            let (_, e_dot) = tuner.input_centres(j);
            assert_eq!(tuner.tune(e, e_dot), tuner.tune_reference(e, e_dot));
        }
    }
    eprintln!(
        "{GRID}x{GRID} grid: largest |tune - tune_reference|: k {:e}, w_o {:e}",
        worst.0, worst.1
    );
    assert_eq!(worst, (0.0, 0.0));
}

#[test]
fn the_tuner_agrees_with_the_sampled_mamdani_inference_on_a_grid() {
    let ranges = TunerRanges::default();
    let tuner = FuzzyTuner::default();
    let k_span = ranges.k_max - ranges.k_min;
    let w_span = ranges.w_o_max - ranges.w_o_min;
    let mut worst = (0.0_f64, 0.0_f64);
    for e in grid(SAMPLED_GRID, ranges.e_max) {
        for e_dot in grid(SAMPLED_GRID, ranges.e_dot_max) {
            let fast = tuner.tune(e, e_dot);
            let sampled = tuner.tune_sampled(e, e_dot, REFERENCE_POINTS);
            worst.0 = worst.0.max((fast.k - sampled.k).abs() / k_span);
            worst.1 = worst.1.max((fast.w_o - sampled.w_o).abs() / w_span);
        }
    }
    eprintln!(
        "{SAMPLED_GRID}x{SAMPLED_GRID} grid vs the {REFERENCE_POINTS}-point sampled centroid: \
         k {:.2e}, w_o {:.2e} of the range",
        worst.0, worst.1
    );
    // The sampled centroid's own error is of the order of its point spacing.
    assert!(worst.0 < 1e-3 && worst.1 < 1e-3, "{worst:?}");
}
