//! The default number of RK4 sub-steps is converged: halving the step changes a 15 s
//! open-loop trajectory by under 1e-6 m.
// Channels are indexed in parallel arrays (q, qd, b0, limits): index loops read best.
#![allow(clippy::needless_range_loop)]

use plant_sim::simulate::OpenLoopRun;
use std::f64::consts::{FRAC_PI_3, FRAC_PI_6};

const TRAJECTORY_SECONDS: f64 = 15.0;
const TOLERANCE_M: f64 = 1e-6;
const TOLERANCE_RAD: f64 = 1e-6;

/// A busy open-loop run: thrust on every vehicle axis, joint torques, a cross current,
/// the arm started off its zero.
fn busy_run() -> OpenLoopRun {
    OpenLoopRun {
        duration_s: TRAJECTORY_SECONDS,
        tau: [30.0, -15.0, 10.0, 0.5, -0.5, 1.0, 0.4, -0.3, 0.1],
        current_speed_m_s: 0.4,
        current_heading_deg: 60.0,
        payload_mass_kg: Some(3.25),
        q0: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, FRAC_PI_3, FRAC_PI_6, 0.3491],
    }
}

fn trajectory(substeps: usize) -> Vec<[f64; 9]> {
    let mut model = plant_sim::default_model();
    model.integrator.substeps = substeps;
    let mut out = Vec::new();
    busy_run().run(&model, |s| out.push(s.q)).unwrap();
    out
}

#[test]
fn halving_the_rk4_step_changes_a_fifteen_second_trajectory_by_under_a_micrometre() {
    let default_substeps = plant_sim::default_model().integrator.substeps;
    let coarse = trajectory(default_substeps);
    let fine = trajectory(2 * default_substeps);
    assert_eq!(coarse.len(), fine.len());
    let (mut worst_m, mut worst_rad) = (0.0f64, 0.0f64);
    for (a, b) in coarse.iter().zip(&fine) {
        for i in 0..3 {
            worst_m = worst_m.max((a[i] - b[i]).abs());
        }
        for i in 3..9 {
            worst_rad = worst_rad.max((a[i] - b[i]).abs());
        }
    }
    // The run really goes somewhere.
    let last = coarse.last().unwrap();
    assert!(
        last[0].hypot(last[1]) > 1.0,
        "vehicle barely moved: {last:?}"
    );
    assert!(worst_m < TOLERANCE_M, "position changed by {worst_m:e} m");
    assert!(
        worst_rad < TOLERANCE_RAD,
        "angles changed by {worst_rad:e} rad"
    );
}
