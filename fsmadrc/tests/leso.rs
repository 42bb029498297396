//! The discrete LESO: where its poles are, why it is discretised by zero-order hold, and how
//! fast it finds a disturbance.

use fsmadrc::leso::current_observer_gains;
use fsmadrc::{Estimator, Leso};

const H: f64 = 1e-3;
const B0: f64 = 0.01;
/// The tuner's bandwidth range, rad/s.
const W_O_MIN: f64 = 400.0;
const W_O_MAX: f64 = 1200.0;

type Matrix = [[f64; 3]; 3];

fn multiply(a: &Matrix, b: &Matrix) -> Matrix {
    let mut c = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            c[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    c
}

/// `[trace, sum of principal 2x2 minors, determinant]`: the characteristic polynomial is
/// `z^3 - trace z^2 + minors z - det`.
fn characteristic_coefficients(m: &Matrix) -> [f64; 3] {
    let trace = m[0][0] + m[1][1] + m[2][2];
    let minors = m[0][0] * m[1][1] - m[0][1] * m[1][0] + m[0][0] * m[2][2] - m[0][2] * m[2][0]
        + m[1][1] * m[2][2]
        - m[1][2] * m[2][1];
    let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    [trace, minors, det]
}

/// `S M S^-1` with `S = diag(1, h, h^2)`: the same eigenvalues, with every state in position
/// units so that entries are of order one and tolerances mean something.
fn scaled(m: &Matrix) -> Matrix {
    let s = [1.0, H, H * H];
    let mut out = *m;
    for i in 0..3 {
        for j in 0..3 {
            out[i][j] = m[i][j] * s[i] / s[j];
        }
    }
    out
}

fn bandwidths() -> impl Iterator<Item = f64> {
    (0..=80).map(|i| W_O_MIN + i as f64 * (W_O_MAX - W_O_MIN) / 80.0)
}

// A triple eigenvalue is ill-conditioned (a rounding error of 1e-16 moves it by about 1e-5), so
// the spectrum is checked exactly where it is well posed: the characteristic polynomial must be
// (z - beta)^3 and (M - beta I)^3 must vanish. Then every eigenvalue is beta and the spectral
// radius is beta.
#[test]
fn error_dynamics_have_spectral_radius_exp_minus_w_o_h_across_the_tuner_range() {
    for w_o in bandwidths() {
        let leso = Leso::new(w_o, B0, H);
        let beta = (-w_o * H).exp();
        assert_eq!(leso.pole(), beta);
        let m = scaled(&leso.error_transition());
        let [trace, minors, det] = characteristic_coefficients(&m);
        assert!(
            (trace - 3.0 * beta).abs() < 1e-9,
            "w_o {w_o}: trace {trace}"
        );
        assert!(
            (minors - 3.0 * beta * beta).abs() < 1e-9,
            "w_o {w_o}: minors {minors}"
        );
        assert!((det - beta.powi(3)).abs() < 1e-9, "w_o {w_o}: det {det}");

        let mut shifted = m;
        for (i, row) in shifted.iter_mut().enumerate() {
            row[i] -= beta;
        }
        let cube = multiply(&multiply(&shifted, &shifted), &shifted);
        let largest = cube.iter().flatten().fold(0.0_f64, |a, v| a.max(v.abs()));
        assert!(
            largest < 1e-9,
            "w_o {w_o}: (M - beta I)^3 has an entry {largest}"
        );
    }
}

#[test]
fn error_dynamics_are_stable_for_every_tuner_bandwidth() {
    for w_o in bandwidths() {
        let beta = Leso::new(w_o, B0, H).pole();
        assert!(beta > 0.0 && beta < 1.0, "w_o {w_o}: pole {beta}");
        // A start error in the disturbance estimate dies out: after 200 ticks it is below
        // 1e-9 of its start even at the slowest bandwidth.
        let m = Leso::new(w_o, B0, H).error_transition();
        let mut e = [0.0, 0.0, 1.0];
        for _ in 0..200 {
            e = std::array::from_fn(|i| (0..3).map(|j| m[i][j] * e[j]).sum());
        }
        assert!(e[2].abs() < 1e-9, "w_o {w_o}: z3 error left {}", e[2]);
    }
}

/// Forward Euler of eq. (26) with the continuous gains of eq. (27-29): `I + h (A - L C)`.
fn forward_euler_error_transition(w_o: f64) -> Matrix {
    let l = [3.0 * w_o, 3.0 * w_o * w_o, w_o.powi(3)];
    [
        [1.0 - H * l[0], H, 0.0],
        [-H * l[1], 1.0, H],
        [-H * l[2], 0.0, 1.0],
    ]
}

fn sign_changes_of_disturbance_error(m: &Matrix, ticks: usize) -> usize {
    let mut e = [0.0, 0.0, 1.0];
    let mut changes = 0;
    for _ in 0..ticks {
        let next: [f64; 3] = std::array::from_fn(|i| (0..3).map(|j| m[i][j] * e[j]).sum());
        if next[2].signum() != e[2].signum() {
            changes += 1;
        }
        e = next;
    }
    changes
}

#[test]
fn forward_euler_rings_with_alternating_sign_at_w_o_h_1_2_where_zoh_does_not() {
    const W_O_H: f64 = 1.2;
    const TICKS: usize = 40;
    let w_o = W_O_H / H;

    let euler = forward_euler_error_transition(w_o);
    // Its poles sit at 1 - w_o h = -0.2, all three.
    let [trace, minors, det] = characteristic_coefficients(&scaled(&euler));
    let pole = 1.0 - W_O_H;
    assert!((trace - 3.0 * pole).abs() < 1e-9);
    assert!((minors - 3.0 * pole * pole).abs() < 1e-9);
    assert!((det - pole.powi(3)).abs() < 1e-9);
    // So once the polynomial factor has peaked, the disturbance error flips sign every tick.
    let mut e = [0.0, 0.0, 1.0];
    let mut previous_sign = 0.0;
    for k in 0..TICKS {
        e = std::array::from_fn(|i| (0..3).map(|j| euler[i][j] * e[j]).sum());
        if k >= 10 {
            assert_eq!(e[2].signum(), -previous_sign, "tick {k}: no sign flip");
        }
        previous_sign = e[2].signum();
    }
    assert!(sign_changes_of_disturbance_error(&euler, TICKS) >= TICKS - 10);

    // The ZOH current observer at the same bandwidth has a positive triple pole: the error
    // polynomial (1 + a k + b k^2) beta^k changes sign at most twice.
    let zoh = Leso::new(w_o, B0, H).error_transition();
    assert!(sign_changes_of_disturbance_error(&zoh, TICKS) <= 2);
}

/// Drives a double integrator `y'' = b0 u + d` (exactly discretised) and the observer side by
/// side; returns the relative disturbance error after every tick.
fn disturbance_errors(
    w_o: f64,
    u: f64,
    disturbance: impl Fn(usize) -> f64,
    ticks: usize,
) -> Vec<(f64, f64)> {
    let mut leso = Leso::new(w_o, B0, H);
    leso.reset(0.0, 0.0);
    let (mut y, mut v) = (0.0, 0.0);
    let mut out = Vec::with_capacity(ticks);
    for k in 0..ticks {
        let d = disturbance(k);
        let acc = B0 * u + d;
        y += v * H + 0.5 * acc * H * H;
        v += acc * H;
        let z = leso.update(y, u, 1);
        out.push((z[2], d));
    }
    out
}

#[test]
fn disturbance_estimate_is_within_one_percent_after_30_ms_at_the_lowest_bandwidth() {
    const DISTURBANCE: f64 = 2.0;
    const INPUT: f64 = 30.0;
    const SETTLE_TICKS: usize = 30;
    let errors = disturbance_errors(W_O_MIN, INPUT, |_| DISTURBANCE, 200);
    for (k, &(z3, d)) in errors.iter().enumerate().skip(SETTLE_TICKS - 1) {
        let relative = (z3 - d).abs() / d;
        assert!(
            relative < 0.01,
            "tick {}: error {:.3}%",
            k + 1,
            100.0 * relative
        );
    }
    // The bound is not loose: at 20 ms the error is still above 1%, as the continuous-time
    // triple pole predicts, (1 + 8 + 32) e^-8 = 1.4%.
    let (z3, d) = errors[19];
    let relative = (z3 - d).abs() / d;
    let continuous = (1.0 + 8.0 + 32.0) * (-8.0_f64).exp();
    assert!(relative > 0.01, "20 ms: {:.3}%", 100.0 * relative);
    assert!(
        (relative - continuous).abs() < 0.005,
        "20 ms: {relative} vs {continuous}"
    );
}

#[test]
fn disturbance_estimate_lags_a_ramp_by_a_bounded_constant() {
    const RAMP_PER_S: f64 = 10.0;
    const TICKS: usize = 2000;
    let errors = disturbance_errors(W_O_MIN, 0.0, |k| RAMP_PER_S * k as f64 * H, TICKS);
    // The continuous observer lags a ramp in xi by 3 xi' / w_o; the discrete one by about the
    // same (plus at most a period of the ramp).
    let lag_bound = 3.0 * RAMP_PER_S / W_O_MIN + RAMP_PER_S * H;
    let last_second: Vec<f64> = errors[TICKS / 2..]
        .iter()
        .map(|(z3, d)| (z3 - d).abs())
        .collect();
    let (lo, hi) = last_second
        .iter()
        .fold((f64::MAX, 0.0_f64), |(lo, hi), &e| (lo.min(e), hi.max(e)));
    assert!(hi <= lag_bound, "lag {hi} above {lag_bound}");
    assert!(hi - lo < 1e-6, "lag still changing: {lo}..{hi}");
}

#[test]
fn bumpless_reset_makes_the_first_update_stationary() {
    const Y: f64 = -2.885;
    const U_HOLD: f64 = 640.0;
    let mut leso = Leso::new(W_O_MAX, B0, H);
    leso.reset(Y, U_HOLD);
    assert_eq!(leso.state(), [Y, 0.0, -B0 * U_HOLD]);
    // Fed the force that holds the plant still and the unchanged position, it stays put.
    let z = leso.update(Y, U_HOLD, 1);
    assert!((z[0] - Y).abs() < 1e-12);
    assert!(z[1].abs() < 1e-12);
    assert!((z[2] + B0 * U_HOLD).abs() < 1e-12);
}

#[test]
fn changing_the_bandwidth_recomputes_the_gains_and_moves_the_pole() {
    let mut leso = Leso::new(W_O_MIN, B0, H);
    leso.set_bandwidth(W_O_MAX);
    assert_eq!(leso.bandwidth(), W_O_MAX);
    assert_eq!(leso.gains(), current_observer_gains(W_O_MAX, H));
    assert!((leso.pole() - (-W_O_MAX * H).exp()).abs() < 1e-15);
}

#[test]
fn gains_approach_the_continuous_ones_for_small_w_o_h() {
    // beta = 1 - w h + ..., so l1 -> 3 w h, l2 -> 3 w^2 h (= h l2_c), l3 -> w^3 h (= h l3_c).
    const W_O: f64 = 1.0;
    let [l1, l2, l3] = current_observer_gains(W_O, H);
    assert!((l1 / (3.0 * W_O * H) - 1.0).abs() < 2e-3);
    assert!((l2 / (3.0 * W_O * W_O * H) - 1.0).abs() < 2e-3);
    assert!((l3 / (W_O.powi(3) * H) - 1.0).abs() < 2e-3);
}

/// A LESO converged on a plant gliding at `SPEED` (no force, no disturbance), then one missed
/// sample: the next measurement comes two periods after the last one. Returns `z3` after it.
fn disturbance_after_a_missed_sample(periods_told: u32) -> f64 {
    const SPEED: f64 = 0.5;
    let mut leso = Leso::new(W_O_MAX, B0, H);
    leso.reset(0.0, 0.0);
    let mut k = 0;
    for _ in 0..500 {
        k += 1;
        leso.update(SPEED * k as f64 * H, 0.0, 1);
    }
    let converged = leso.state();
    assert!((converged[1] - SPEED).abs() < 1e-9 && converged[2].abs() < 1e-6);
    k += 2;
    leso.update(SPEED * k as f64 * H, 0.0, periods_told)[2]
}

#[test]
fn a_missed_sample_is_predicted_across_instead_of_read_as_a_disturbance() {
    // Told the gap, the observer predicts over both periods: nothing to correct.
    let across = disturbance_after_a_missed_sample(2);
    assert!(
        across.abs() < 1e-6,
        "z3 = {across} after a gap predicted across"
    );
    // Not told, it mistakes one period's motion, 0.5 mm, for an innovation: l3 * 0.5 mm,
    // a spike of hundreds of m/s^2 at the tuner's top bandwidth.
    let blind = disturbance_after_a_missed_sample(1);
    let l3 = current_observer_gains(W_O_MAX, H)[2];
    assert!(
        (blind - l3 * 0.5 * H).abs() < 1e-6 * blind.abs(),
        "z3 = {blind}, l3 = {l3}"
    );
    assert!(blind > 100.0, "z3 = {blind}");
}

#[test]
fn resume_keeps_the_disturbance_estimate_and_lands_the_next_update_on_the_measurement() {
    const Y: f64 = 1.25;
    const Y_DOT: f64 = -0.4;
    const U_APPLIED: f64 = 75.0;
    let mut leso = Leso::new(W_O_MAX, B0, H);
    leso.reset(0.0, 0.0);
    for k in 1..=300 {
        // A disturbance of 2 m/s^2 pushing a plant the observer does not drive.
        let t = k as f64 * H;
        leso.update(t * t, 0.0, 1);
    }
    let z3 = leso.state()[2];
    assert!((z3 - 2.0).abs() < 1e-3, "z3 = {z3}");
    leso.resume(Y, Y_DOT, U_APPLIED);
    assert_eq!(leso.state()[2], z3);
    let z = leso.update(Y, U_APPLIED, 1);
    assert!((z[0] - Y).abs() < 1e-12, "z1 = {}", z[0]);
    assert!((z[1] - Y_DOT).abs() < 1e-9, "z2 = {}", z[1]);
    assert!((z[2] - z3).abs() < 1e-6, "z3 = {} after, {z3} before", z[2]);
}
