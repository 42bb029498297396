//! A constant surge force reaches the terminal speed of the model's own damping balance.
// Channels are indexed in parallel arrays (q, qd, b0, limits): index loops read best.
#![allow(clippy::needless_range_loop)]

use crate::common::{still_scenario, ZERO};
use plant_sim::{AuvmsModel, Simulator};

const SURGE_FORCE_N: f64 = 20.0;
const SETTLE_SECONDS: f64 = 40.0;
const AVERAGE_SECONDS: f64 = 10.0;
/// Attitude and joints are held at zero by a stiff PD law, as any vehicle under way is:
/// left free, the hull turns broadside (the Munk moment of its added mass) and the arm
/// folds in the flow, and the balance below no longer describes it.
const HOLD_STIFFNESS: [f64; 6] = [200.0, 200.0, 200.0, 20.0, 20.0, 20.0];
const HOLD_DAMPING: [f64; 6] = [60.0, 60.0, 60.0, 4.0, 4.0, 4.0];

fn surge_with_hold(sim: &Simulator) -> [f64; 9] {
    let s = sim.snapshot();
    let mut u = ZERO;
    u[0] = SURGE_FORCE_N;
    for k in 0..6 {
        u[3 + k] = -HOLD_STIFFNESS[k] * s.q[3 + k] - HOLD_DAMPING[k] * s.qd[3 + k];
    }
    u
}

/// Speed U at which `F = d_L U + d_Q U^2`, with the hull's surge linear and quadratic
/// damping and the strip drag of the arm's links across the flow. With the arm at zero the
/// first link stands vertical (full cross-flow, `0.5 rho C_D 2r L`) and the other two lie
/// along x (no cross-flow).
fn terminal_speed(model: &AuvmsModel, force: f64) -> f64 {
    let rho = model.water.density_kg_m3;
    let link = &model.links[0];
    let cd = model.flow.coefficients(0.0).drag;
    let d_lin = model.vehicle.linear_damping[0];
    let d_quad =
        model.vehicle.quadratic_damping[0] + 0.5 * rho * cd * 2.0 * link.radius_m * link.length_m;
    (-d_lin + (d_lin * d_lin + 4.0 * d_quad * force).sqrt()) / (2.0 * d_quad)
}

#[test]
fn a_constant_surge_force_reaches_the_terminal_speed_of_the_damping_balance() {
    let params = plant_sim::default_model();
    let model = AuvmsModel::new(&params);
    let expected = terminal_speed(&model, SURGE_FORCE_N);
    let mut sim = Simulator::new(&params, &still_scenario(ZERO, ZERO)).unwrap();
    let period = sim.period_s();
    let steps = |seconds: f64| (seconds / period).round() as usize;
    for _ in 0..steps(SETTLE_SECONDS) {
        let u = surge_with_hold(&sim);
        sim.step(&u);
    }
    // Average over the lift's oscillation.
    let (mut sum, n) = (0.0, steps(AVERAGE_SECONDS));
    for _ in 0..n {
        let u = surge_with_hold(&sim);
        sim.step(&u);
        sum += sim.snapshot().qd[0];
    }
    let speed = sum / n as f64;
    assert!(
        ((speed - expected) / expected).abs() < 0.01,
        "speed {speed} m/s, damping balance {expected} m/s"
    );
}
