//! The payload at the end effector: its weight minus its buoyancy, at its scheduled times.

// Channels are indexed in parallel arrays (q, qd, b0, limits): index loops read best.
#![allow(clippy::needless_range_loop)]

use crate::common::{run_for, still_scenario, ZERO};
use auvms_scenario::PayloadEvent;
use plant_sim::dynamics::Dynamics;
use plant_sim::{AuvmsModel, Simulator};
use std::f64::consts::{FRAC_PI_3, FRAC_PI_6};

const PAYLOAD_KG: f64 = 3.25;
const ALUMINIUM_KG_M3: f64 = 2700.0;
const ARM_Q: [f64; 9] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, FRAC_PI_3, FRAC_PI_6, 0.3491];

fn net_weight_n(params: &plant_sim::ModelParams) -> f64 {
    let w = &params.water;
    (PAYLOAD_KG - w.density_kg_m3 * PAYLOAD_KG / ALUMINIUM_KG_M3) * w.gravity_m_s2
}

#[test]
fn attaching_the_payload_changes_the_net_vertical_force_by_its_weight_minus_its_buoyancy() {
    let params = plant_sim::default_model();
    let model = AuvmsModel::new(&params);
    let payload = model.payload(PAYLOAD_KG, ALUMINIUM_KG_M3);
    let without = model.generalized_gravity(&ARM_Q, None);
    let with = model.generalized_gravity(&ARM_Q, Some(&payload));
    let expected = net_weight_n(&params);
    assert!(
        (with[2] - without[2] - expected).abs() < 1e-9,
        "{} vs {expected}",
        with[2] - without[2]
    );
    // No horizontal force, and the neutral system alone feels nothing.
    assert!(with[0].abs() < 1e-9 && with[1].abs() < 1e-9);
    assert!(without.iter().all(|g| g.abs() < 1e-9), "{without:?}");
    // Held forward of the CG, it pitches the nose down (negative pitch torque).
    assert!(with[4] < 0.0, "pitch torque {}", with[4]);
}

#[test]
fn with_the_payload_held_the_system_sinks_with_the_payloads_net_weight() {
    const SECONDS: f64 = 0.002;
    let params = plant_sim::default_model();
    let mut scenario = still_scenario(ARM_Q, ZERO);
    scenario.payload.push(PayloadEvent {
        mass_kg: PAYLOAD_KG,
        density_kg_m3: ALUMINIUM_KG_M3,
        attach_s: 0.0,
        detach_s: None,
    });
    let mut sim = Simulator::new(&params, &scenario).unwrap();
    run_for(&mut sim, SECONDS, &ZERO, |_| {});
    // Rate of the total (bodies plus carried water) momentum is the net external force.
    let (p, _) = sim.momentum_ned();
    let expected = net_weight_n(&params) * SECONDS;
    assert!(
        ((p[2] - expected) / expected).abs() < 1e-3,
        "{} vs {expected}",
        p[2]
    );
}

#[test]
fn the_payload_is_held_exactly_between_its_pick_up_and_drop_off_times() {
    let mut scenario = still_scenario(ARM_Q, ZERO);
    scenario.payload.push(PayloadEvent {
        mass_kg: PAYLOAD_KG,
        density_kg_m3: ALUMINIUM_KG_M3,
        attach_s: 0.5,
        detach_s: Some(1.0),
    });
    let mut sim = Simulator::new(&plant_sim::default_model(), &scenario).unwrap();
    assert!(!sim.snapshot().payload_attached);
    run_for(&mut sim, 1.5, &ZERO, |s| {
        let snap = s.snapshot();
        let expected = snap.time_s >= 0.5 - 1e-9 && snap.time_s < 1.0 - 1e-9;
        assert_eq!(snap.payload_attached, expected, "t = {}", snap.time_s);
    });
}

#[test]
fn a_payload_held_from_the_start_keeps_the_initial_rates_and_a_later_grab_conserves_momentum() {
    let mut qd = ZERO;
    qd[0] = 0.4;
    qd[6] = 0.5;
    let event = |attach_s| PayloadEvent {
        mass_kg: PAYLOAD_KG,
        density_kg_m3: ALUMINIUM_KG_M3,
        attach_s,
        detach_s: None,
    };
    let params = plant_sim::default_model();
    let mut from_start = still_scenario(ARM_Q, qd);
    from_start.payload.push(event(0.0));
    let sim = Simulator::new(&params, &from_start).unwrap();
    assert!(sim.snapshot().payload_attached);
    assert!(
        (sim.snapshot().qd[0] - 0.4).abs() < 1e-12 && (sim.snapshot().qd[6] - 0.5).abs() < 1e-12
    );

    // A grab at 1 ms: the payload at rest joins the moving arm; total momentum is unchanged
    // by the grab (vacuum without gravity, so nothing else acts).
    let mut vacuum = params.clone();
    vacuum.water.density_kg_m3 = 0.0;
    vacuum.water.gravity_m_s2 = 0.0;
    let mut later = still_scenario(ARM_Q, qd);
    later.payload.push(event(0.001));
    let mut sim = Simulator::new(&vacuum, &later).unwrap();
    let (p0, _) = sim.momentum_ned();
    let energy_before = sim.kinetic_energy();
    sim.step(&ZERO);
    assert!(sim.snapshot().payload_attached);
    let (p1, _) = sim.momentum_ned();
    for k in 0..3 {
        assert!((p1[k] - p0[k]).abs() < 1e-9, "{p1:?} vs {p0:?}");
    }
    // An inelastic grab loses kinetic energy.
    assert!(sim.kinetic_energy() < energy_before - 1e-6);
}

#[test]
fn the_nominal_models_joint_restoring_torques_are_the_simulators_generalized_gravity() {
    let model = AuvmsModel::new(&plant_sim::default_model());
    let payload = model.payload(PAYLOAD_KG, ALUMINIUM_KG_M3);
    let tilted = [0.4, -0.2, 1.0, 0.5, -0.4, 0.7, FRAC_PI_3, FRAC_PI_6, 0.3491];
    for q in [ARM_Q, tilted] {
        for held in [None, Some(&payload)] {
            let g = model.generalized_gravity(&q, held);
            let joints = model.joint_restoring_torques(&q, held);
            for i in 0..3 {
                assert!(
                    (joints[i] - g[6 + i]).abs() < 1e-9 * (1.0 + g[6 + i].abs()),
                    "joint {i} at {q:?} (payload {}): {} against the simulator's {}",
                    held.is_some(),
                    joints[i],
                    g[6 + i]
                );
                // The links are neutrally buoyant: only the payload weighs on the joints.
                if held.is_some() && (i > 0 || q == tilted) {
                    assert!(
                        g[6 + i].abs() > 1e-3,
                        "joint {i}: a torque the test can see: {g:?}"
                    );
                }
            }
        }
    }
}
