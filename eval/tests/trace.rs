//! A run's trace: angles wrapped into (-pi, pi].

use auvms_eval::trace::wrap_angle;

#[test]
fn a_yaw_error_across_pi_is_small() {
    let wrapped = wrap_angle(2.0 * std::f64::consts::PI - 0.1);
    assert!((wrapped + 0.1).abs() < 1e-12, "{wrapped}");
}
