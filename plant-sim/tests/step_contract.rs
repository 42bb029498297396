//! What every step reports, and how it treats its input.
// Channels are indexed in parallel arrays (q, qd, b0, limits): index loops read best.
#![allow(clippy::needless_range_loop)]

use crate::common::{run_for, still_scenario, ZERO};
use plant_sim::{AuvmsModel, Simulator};

const LIMIT: f64 = 50.0;
/// A tumbling start: attitude and arm away from zero, everything moving.
const Q0: [f64; 9] = [0.0, 0.0, 0.0, 0.2, -0.3, 0.5, 1.0, 0.5, -0.4];
const QD0: [f64; 9] = [0.3, -0.2, 0.1, 0.4, -0.3, 0.5, 1.0, -0.8, 0.6];

fn tumbling() -> Simulator {
    let mut s = still_scenario(Q0, QD0);
    s.actuator_limits = [LIMIT; 9];
    Simulator::new(&plant_sim::default_model(), &s).unwrap()
}

#[test]
fn the_simulator_can_move_to_another_thread_and_be_cloned() {
    fn send_clone<T: Send + Clone>() {}
    send_clone::<Simulator>();
}

#[test]
fn inputs_are_clamped_to_the_actuator_limits_and_non_finite_inputs_count_as_zero() {
    let mut sim = tumbling();
    let u = [
        2.0 * LIMIT,
        -3.0 * LIMIT,
        10.0,
        f64::NAN,
        f64::INFINITY,
        -1.0,
        0.0,
        0.5,
        f64::NEG_INFINITY,
    ];
    sim.step(&u);
    let applied = sim.snapshot().u_applied;
    assert_eq!(
        applied,
        [LIMIT, -LIMIT, 10.0, 0.0, 0.0, -1.0, 0.0, 0.5, 0.0]
    );
    assert!(sim.snapshot().q.iter().all(|v| v.is_finite()));
}

#[test]
fn the_reported_disturbance_is_the_true_acceleration_minus_b0_times_the_applied_input() {
    let mut sim = tumbling();
    let u = [20.0, -10.0, 5.0, 1.0, -1.0, 2.0, 0.3, -0.2, 0.1];
    sim.step(&u);
    let s = sim.snapshot();
    let b0 = sim.nominal_b0();
    for i in 0..9 {
        assert_eq!(
            s.disturbance_true[i],
            s.qdd_true[i] - b0[i] * s.u_applied[i]
        );
    }
}

#[test]
fn nominal_b0_is_the_inverse_mass_matrix_diagonal_at_the_initial_configuration() {
    let sim = tumbling();
    let params = plant_sim::default_model();
    let m = AuvmsModel::new(&params).mass_matrix(&Q0, None);
    let inverse = m.try_inverse().unwrap();
    let b0 = sim.nominal_b0();
    assert_eq!(b0, plant_sim::nominal_b0(&params, &Q0));
    for i in 0..9 {
        assert!((b0[i] / inverse[(i, i)] - 1.0).abs() < 1e-9, "channel {i}");
        // Never below the paper's 1 / M_ii (Cauchy-Schwarz for a positive definite M).
        assert!(b0[i] * m[(i, i)] >= 1.0 - 1e-12, "channel {i}");
    }
}

#[test]
fn one_newton_metre_on_a_joint_alone_accelerates_it_by_b0() {
    // From rest with gravity and water forces in balance, q_i'' = (M^-1 u)_i = b0_i for a unit
    // input on channel i alone: the gain the observers assume.
    let params = plant_sim::default_model();
    let mut scenario = auvms_scenario::load_scenario("task1").unwrap();
    scenario.current = Default::default();
    scenario.payload.clear();
    let sim = plant_sim::Simulator::new(&params, &scenario).unwrap();
    let b0 = sim.nominal_b0();
    for channel in [0, 5, 7, 8] {
        let mut probe = sim.clone();
        let mut u = [0.0; 9];
        u[channel] = 1.0;
        probe.step(&u);
        let qdd = probe.snapshot().qdd_true[channel];
        assert!(
            ((qdd - b0[channel]) / b0[channel]).abs() < 0.02,
            "channel {channel}: q'' {qdd}, b0 {}",
            b0[channel]
        );
    }
}

#[test]
fn the_true_acceleration_is_the_derivative_of_the_reported_rates() {
    // Central difference of q' over two periods against the reported q'' (which includes the
    // T(Theta)' term of the Euler-angle rates).
    let mut sim = tumbling();
    let u = [20.0, -10.0, 5.0, 1.0, -1.0, 2.0, 0.3, -0.2, 0.1];
    let h = sim.period_s();
    sim.step(&u);
    let before = sim.snapshot();
    sim.step(&u);
    let mid = sim.snapshot();
    sim.step(&u);
    let after = sim.snapshot();
    for i in 0..9 {
        let difference = (after.qd[i] - before.qd[i]) / (2.0 * h);
        let scale = mid.qdd_true[i].abs().max(1.0);
        assert!(
            (difference - mid.qdd_true[i]).abs() < 1e-5 * scale,
            "channel {i}: {difference} vs {}",
            mid.qdd_true[i]
        );
    }
}

#[test]
fn the_reported_rates_are_euler_angle_rates_consistent_with_the_angles() {
    let mut sim = tumbling();
    let h = sim.period_s();
    sim.step(&ZERO);
    let before = sim.snapshot();
    sim.step(&ZERO);
    let mid = sim.snapshot();
    sim.step(&ZERO);
    let after = sim.snapshot();
    for i in 0..9 {
        let difference = (after.q[i] - before.q[i]) / (2.0 * h);
        assert!((difference - mid.qd[i]).abs() < 1e-5, "channel {i}");
    }
}

#[test]
fn a_clone_runs_the_same_future_bit_for_bit() {
    let mut scenario = auvms_scenario::load_scenario("task1").unwrap();
    scenario.initial.qd = ZERO;
    let mut a = Simulator::new(&plant_sim::default_model(), &scenario).unwrap();
    run_for(&mut a, 0.2, &[1.0; 9], |_| {});
    let mut b = a.clone();
    run_for(&mut a, 0.5, &[1.0; 9], |_| {});
    run_for(&mut b, 0.5, &[1.0; 9], |_| {});
    assert_eq!(a.snapshot(), b.snapshot());
}

#[test]
fn task_one_runs_to_its_end_with_gusts_and_the_payload_under_a_simple_hold() {
    // A PD hold on every channel about the start: the plant stays finite and carries the
    // payload over exactly [5, 10) s.
    let scenario = auvms_scenario::load_scenario("task1").unwrap();
    let mut sim = Simulator::new(&plant_sim::default_model(), &scenario).unwrap();
    let q_ref = scenario.initial.q;
    let kp = [200.0, 200.0, 200.0, 50.0, 50.0, 50.0, 20.0, 20.0, 20.0];
    let kd = [100.0, 100.0, 100.0, 10.0, 10.0, 10.0, 4.0, 4.0, 4.0];
    let steps = (scenario.duration_s / sim.period_s()).round() as usize;
    let mut held = 0usize;
    for _ in 0..steps {
        let s = sim.snapshot();
        let u: [f64; 9] = std::array::from_fn(|i| -kp[i] * (s.q[i] - q_ref[i]) - kd[i] * s.qd[i]);
        sim.step(&u);
        let s = sim.snapshot();
        assert!(s
            .q
            .iter()
            .chain(&s.qd)
            .chain(&s.qdd_true)
            .all(|v| v.is_finite()));
        held += s.payload_attached as usize;
    }
    assert!(!sim.diverged());
    assert_eq!(held, 5000);
    let s = sim.snapshot();
    for i in 0..3 {
        assert!(
            (s.q[i] - q_ref[i]).abs() < 0.5,
            "channel {i} wandered to {}",
            s.q[i]
        );
    }
}

#[test]
fn the_other_disturbance_moves_the_plant_and_shows_in_the_true_disturbance() {
    // A constant push on z (zero frequency): at rest q'' = M^-1 tau_o, all of it in xi.
    const PUSH_N: f64 = 12.0;
    let mut scenario = still_scenario(ZERO, ZERO);
    scenario
        .disturbance
        .sinusoids
        .push(auvms_scenario::Sinusoid {
            channel: 2,
            amplitude: PUSH_N,
            frequency_hz: 0.0,
            phase_rad: std::f64::consts::FRAC_PI_2,
        });
    let params = plant_sim::default_model();
    let mut sim = Simulator::new(&params, &scenario).unwrap();
    sim.step(&ZERO);
    let m_inv = AuvmsModel::new(&params)
        .mass_matrix(&ZERO, None)
        .try_inverse()
        .unwrap();
    let expected = m_inv[(2, 2)] * PUSH_N;
    let xi = sim.snapshot().disturbance_true[2];
    assert!(
        ((xi - expected) / expected).abs() < 1e-2,
        "{xi} vs {expected}"
    );
    assert!(sim.snapshot().qd[2] > 0.0);
}
