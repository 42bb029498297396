//! Shared set-up of the plant tests.
#![allow(dead_code)]

use auvms_scenario::Scenario;
use plant_sim::params::ModelParams;
use plant_sim::simulate::OpenLoopRun;
use plant_sim::Simulator;

/// A still scenario (no current, no disturbance, no payload, limits out of the way) starting
/// at `q0` with rates `qd0`.
pub fn still_scenario(q0: [f64; 9], qd0: [f64; 9]) -> Scenario {
    let mut s = OpenLoopRun {
        q0,
        ..OpenLoopRun::default()
    }
    .scenario();
    s.initial.qd = qd0;
    s
}

/// The default model with every dissipative, restoring and lift effect switched off.
pub fn conservative_model() -> ModelParams {
    let mut m = plant_sim::default_model();
    m.water.gravity_m_s2 = 0.0;
    m.vehicle.drag_coefficient = 0.0;
    m.vehicle.linear_damping_time_constants_s = [f64::INFINITY; 4];
    m.vehicle.roll_pitch_damping_ratios = [0.0; 2];
    let f = &mut m.arm.flow;
    f.drag_coefficient_subcritical = 0.0;
    f.drag_coefficient_transcritical = 0.0;
    f.lift_coefficient_subcritical = 0.0;
    f.lift_coefficient_supercritical = 0.0;
    m
}

/// Steps `sim` for `seconds` with constant `u`, calling `each` after every step.
pub fn run_for(sim: &mut Simulator, seconds: f64, u: &[f64; 9], mut each: impl FnMut(&Simulator)) {
    let steps = (seconds / sim.period_s()).round() as u64;
    for _ in 0..steps {
        sim.step(u);
        each(sim);
    }
}

pub const ZERO: [f64; 9] = [0.0; 9];
