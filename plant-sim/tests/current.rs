//! The ocean current: the vehicle drifts with it; the Gauss-Markov states are seeded and
//! bounded.

use crate::common;
use crate::common::{run_for, ZERO};
use auvms_scenario::{CurrentGaussMarkov, GaussMarkov};
use plant_sim::simulate::OpenLoopRun;
use plant_sim::Simulator;

const CURRENT_SPEED_M_S: f64 = 0.5;
const DRIFT_SECONDS: f64 = 60.0;

#[test]
fn with_no_input_the_vehicle_converges_to_the_current_velocity_within_one_percent() {
    for heading_deg in [0.0, 45.0, 120.0] {
        let run = OpenLoopRun {
            current_speed_m_s: CURRENT_SPEED_M_S,
            current_heading_deg: heading_deg,
            ..OpenLoopRun::default()
        };
        let mut sim = Simulator::new(&plant_sim::default_model(), &run.scenario()).unwrap();
        run_for(&mut sim, DRIFT_SECONDS, &ZERO, |_| {});
        let h = f64::to_radians(heading_deg);
        let water = [
            CURRENT_SPEED_M_S * h.cos(),
            CURRENT_SPEED_M_S * h.sin(),
            0.0,
        ];
        let qd = sim.snapshot().qd;
        let error =
            ((qd[0] - water[0]).powi(2) + (qd[1] - water[1]).powi(2) + (qd[2] - water[2]).powi(2))
                .sqrt();
        assert!(
            error < 0.01 * CURRENT_SPEED_M_S,
            "heading {heading_deg}: velocity {:?} vs current {water:?}",
            &qd[..3]
        );
    }
}

fn gusty_scenario(seed: u64) -> auvms_scenario::Scenario {
    let mut s = OpenLoopRun {
        current_speed_m_s: 0.3,
        current_heading_deg: 30.0,
        ..OpenLoopRun::default()
    }
    .scenario();
    s.seed = seed;
    s.current.gauss_markov = Some(CurrentGaussMarkov {
        speed: GaussMarkov {
            mu_per_s: 0.5,
            sigma: 0.2,
            bound: 0.1,
        },
        heading: GaussMarkov {
            mu_per_s: 0.5,
            sigma: 30.0,
            bound: 15.0,
        },
        elevation: GaussMarkov {
            mu_per_s: 0.5,
            sigma: 5.0,
            bound: 3.0,
        },
        smoothing_s: 0.0,
    });
    s
}

fn current_history(seed: u64, steps: usize) -> Vec<[f64; 3]> {
    let mut sim = Simulator::new(&plant_sim::default_model(), &gusty_scenario(seed)).unwrap();
    (0..steps)
        .map(|_| {
            sim.step(&ZERO);
            sim.current_polar()
        })
        .collect()
}

#[test]
fn the_gauss_markov_current_is_the_same_for_the_same_seed_and_differs_between_seeds() {
    let a = current_history(11, 2000);
    let b = current_history(11, 2000);
    let c = current_history(12, 2000);
    assert_eq!(a, b);
    assert_ne!(a, c);
    // It really varies.
    let speeds: Vec<f64> = a.iter().map(|x| x[0]).collect();
    let spread = speeds.iter().cloned().fold(f64::MIN, f64::max)
        - speeds.iter().cloned().fold(f64::MAX, f64::min);
    assert!(spread > 0.01, "speed spread {spread}");
}

#[test]
fn the_gauss_markov_current_stays_within_its_bounds() {
    // sigma is twice the bound, so the clamp is exercised.
    for x in current_history(3, 20_000) {
        assert!(
            (0.2 - 1e-12..=0.4 + 1e-12).contains(&x[0]),
            "speed {}",
            x[0]
        );
        assert!(
            (15.0 - 1e-9..=45.0 + 1e-9).contains(&x[1]),
            "heading {}",
            x[1]
        );
        assert!(
            (-3.0 - 1e-9..=3.0 + 1e-9).contains(&x[2]),
            "elevation {}",
            x[2]
        );
    }
}

/// A neutrally buoyant system whose every body has its centre of buoyancy at its centre of
/// mass, at rest in water that accelerates uniformly, is carried with the water: the
/// Froude-Krylov force `rho V a_w` and the added-mass force `A a_w` together accelerate each
/// body by exactly `a_w` (`(rho V + A) / (m + A) = 1` for `rho V = m`), and nothing turns.
/// Without either term the bodies would lag or lead the water.
#[test]
fn accelerating_water_carries_a_neutrally_buoyant_system_with_it() {
    use plant_sim::dynamics::{state_at_rest, Dynamics, Environment, Vector9};
    let mut params = common::conservative_model();
    params.vehicle.center_of_buoyancy_m = [0.0; 3];
    let model = plant_sim::AuvmsModel::new(&params);
    let x = state_at_rest(&[0.0, 0.0, 0.0, 0.1, -0.2, 0.3, 1.0, 0.5, 0.35]);
    let a_w = nalgebra::Vector3::new(0.4, -0.3, 0.2);
    let env = Environment {
        current_ned_m_s: nalgebra::Vector3::zeros(),
        current_accel_ned_m_s2: a_w,
        payload: None,
    };
    let qdd = model.evaluate(&x, &Vector9::zeros(), &env).unwrap().qdd;
    for i in 0..3 {
        assert!((qdd[i] - a_w[i]).abs() < 1e-9, "q''[{i}] = {}", qdd[i]);
    }
    for i in 3..9 {
        assert!(qdd[i].abs() < 1e-9, "q''[{i}] = {}", qdd[i]);
    }
}
