//! Invariants of the undamped dynamics: energy without dissipation, momentum without any
//! external force.
// Channels are indexed in parallel arrays (q, qd, b0, limits): index loops read best.
#![allow(clippy::needless_range_loop)]

use std::f64::consts::{FRAC_PI_4, FRAC_PI_6};

use crate::common::{conservative_model, run_for, still_scenario, ZERO};
use plant_sim::Simulator;

const SWING_SECONDS: f64 = 10.0;
const ENERGY_TOLERANCE: f64 = 1e-6;
const MOMENTUM_TOLERANCE: f64 = 1e-9;
/// Arm at (30, 45, -30) degrees, joints swinging.
const ARM_Q: [f64; 3] = [FRAC_PI_6, FRAC_PI_4, -FRAC_PI_6];
const ARM_QD: [f64; 3] = [1.0, -1.5, 2.0];

fn swinging_start() -> ([f64; 9], [f64; 9]) {
    let mut q = ZERO;
    let mut qd = ZERO;
    q[6..].copy_from_slice(&ARM_Q);
    qd[6..].copy_from_slice(&ARM_QD);
    (q, qd)
}

#[test]
fn kinetic_energy_is_conserved_while_the_arm_swings_without_damping_restoring_or_input() {
    let (q, qd) = swinging_start();
    let mut sim = Simulator::new(&conservative_model(), &still_scenario(q, qd)).unwrap();
    let e0 = sim.kinetic_energy();
    assert!(e0 > 0.1, "the arm must start with real energy, got {e0} J");
    let mut worst: f64 = 0.0;
    run_for(&mut sim, SWING_SECONDS, &ZERO, |s| {
        worst = worst.max((s.kinetic_energy() - e0).abs() / e0);
    });
    // The vehicle really moved: the coupling is in the model.
    let yaw = sim.snapshot().q[5];
    assert!(yaw.abs() > 1e-3, "vehicle yaw {yaw} rad: no coupling");
    assert!(worst < ENERGY_TOLERANCE, "relative energy drift {worst:e}");
}

fn vacuum_without_gravity() -> plant_sim::ModelParams {
    let mut m = plant_sim::default_model();
    m.water.density_kg_m3 = 0.0;
    m.water.gravity_m_s2 = 0.0;
    m
}

#[test]
fn momentum_is_conserved_in_vacuum_without_gravity() {
    let (q, mut qd) = swinging_start();
    // The vehicle drifts and tumbles too.
    qd[..6].copy_from_slice(&[0.3, -0.2, 0.1, 0.2, -0.1, 0.3]);
    let mut sim = Simulator::new(&vacuum_without_gravity(), &still_scenario(q, qd)).unwrap();
    let (p0, l0) = sim.momentum_ned();
    let norm = |v: [f64; 3]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let (p_scale, l_scale) = (norm(p0), norm(l0));
    assert!(p_scale > 1.0 && l_scale > 1.0);
    run_for(&mut sim, SWING_SECONDS, &ZERO, |s| {
        let (p, l) = s.momentum_ned();
        for k in 0..3 {
            assert!(
                (p[k] - p0[k]).abs() < MOMENTUM_TOLERANCE * p_scale,
                "t = {}: linear momentum {p:?} vs {p0:?}",
                s.time_s()
            );
            assert!(
                (l[k] - l0[k]).abs() < MOMENTUM_TOLERANCE * l_scale,
                "t = {}: angular momentum {l:?} vs {l0:?}",
                s.time_s()
            );
        }
    });
}

#[test]
fn a_joint_one_torque_yaws_the_vehicle_the_opposite_way() {
    const TORQUE_N_M: f64 = 1.0;
    let mut sim = Simulator::new(&vacuum_without_gravity(), &still_scenario(ZERO, ZERO)).unwrap();
    let mut u = ZERO;
    u[6] = TORQUE_N_M;
    run_for(&mut sim, 1.0, &u, |_| {});
    let s = sim.snapshot();
    assert!(s.qd[6] > 0.0, "joint 1 turns with its torque: {}", s.qd[6]);
    assert!(s.qd[5] < 0.0, "the vehicle yaws against it: {}", s.qd[5]);
    assert!(s.q[5] < 0.0);
    // Angular momentum about the vertical stays zero: the two spins cancel.
    let (_, l) = sim.momentum_ned();
    assert!(l[2].abs() < 1e-9, "vertical angular momentum {}", l[2]);
}
