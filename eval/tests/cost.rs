//! The tuning cost: its scale, its divergence penalty, its weight on command variation.

use auvms_eval::cost::{tuning_cost, DIVERGED, VARIATION_SCALE_PER_S, VARIATION_WEIGHT};
use auvms_eval::metrics::ERROR_SCALE;
use auvms_eval::trace::blank_telemetry;
use auvms_eval::trace::Trace;
use ipc_types::CHANNELS;

fn run(offset: [f64; CHANNELS]) -> Trace {
    let ticks = (0..100)
        .map(|k| {
            let mut t = blank_telemetry();
            t.sim_time_ns = k * 1_000_000;
            t.q = offset;
            t.q_true = offset;
            t
        })
        .collect();
    Trace::new("test", ticks)
}

#[test]
fn one_scale_unit_of_error_on_every_channel_costs_one() {
    let cost = tuning_cost(&run(ERROR_SCALE), &[100.0; CHANNELS], 0.1);
    assert!((cost - 1.0).abs() < 1e-12, "{cost}");
}

#[test]
fn a_non_finite_state_costs_the_divergence_penalty() {
    let mut offset = [0.0; CHANNELS];
    offset[4] = f64::NAN;
    assert_eq!(tuning_cost(&run(offset), &[100.0; CHANNELS], 0.1), DIVERGED);
}

#[test]
fn a_chattering_command_costs_more_than_a_steady_one_with_the_same_error() {
    let steady = run(ERROR_SCALE);
    let mut chatter = steady.clone();
    for (k, t) in chatter.ticks.iter_mut().enumerate() {
        t.u[6] = if k % 2 == 0 { 100.0 } else { -100.0 };
    }
    let (limits, duration_s) = ([100.0; CHANNELS], 0.1);
    let (a, b) = (
        tuning_cost(&steady, &limits, duration_s),
        tuning_cost(&chatter, &limits, duration_s),
    );
    // 99 switches of two limits in 0.1 s: 1980 limits per second.
    let expected = VARIATION_WEIGHT * 1980.0 / VARIATION_SCALE_PER_S;
    assert!((b - a - expected).abs() < 1e-9, "{a} vs {b}");
}
