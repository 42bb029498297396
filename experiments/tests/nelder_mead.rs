//! The Nelder-Mead minimiser on known functions.

use auvms_experiments::nelder_mead::minimise;

#[test]
fn finds_the_minimum_of_the_rosenbrock_valley() {
    let rosenbrock = |x: &[f64]| (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
    let m = minimise(rosenbrock, &[-1.2, 1.0], &[0.5, 0.5], 2000, 1e-14);
    assert!(
        (m.x[0] - 1.0).abs() < 1e-3 && (m.x[1] - 1.0).abs() < 1e-3,
        "{m:?}"
    );
}

#[test]
fn never_exceeds_its_budget_by_more_than_one_shrink() {
    let bowl = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>();
    let m = minimise(bowl, &[3.0; 4], &[1.0; 4], 30, 0.0);
    assert!(m.evaluations <= 30 + 4, "{}", m.evaluations);
}

#[test]
fn a_diverging_region_is_avoided() {
    let cost = |x: &[f64]| {
        if x[0] > 2.0 {
            f64::NAN
        } else {
            (x[0] - 1.5).powi(2)
        }
    };
    let m = minimise(cost, &[0.0], &[1.0], 200, 1e-12);
    assert!((m.x[0] - 1.5).abs() < 1e-3, "{m:?}");
}
