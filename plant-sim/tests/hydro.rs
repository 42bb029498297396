//! Hydrodynamic building blocks against closed forms.

use nalgebra::{Vector3, Vector6};
use plant_sim::hydro::{CylinderFlow, StripCylinder};
use plant_sim::model::vehicle::lamb_k_factors;

const RHO: f64 = 1025.0;
const NU: f64 = 1.05e-6;
const LENGTH_M: f64 = 0.29;
const RADIUS_M: f64 = 0.0327;

fn cylinder(flow: &CylinderFlow, strips: usize) -> StripCylinder<'_> {
    StripCylinder {
        flow,
        axis: Vector3::x(),
        length_m: LENGTH_M,
        radius_m: RADIUS_M,
        strips,
        density_kg_m3: RHO,
        kinematic_viscosity_m2_s: NU,
    }
}

#[test]
fn a_cylinder_in_uniform_cross_flow_feels_the_drag_of_eq_6_at_its_middle() {
    let model = plant_sim::default_model();
    let flow = CylinderFlow::new(&model.arm.flow);
    let speed = 0.8;
    // Link at rest, water flowing along +y: drag pushes along +y, lift is zero at phase 0.
    let (f, _) = cylinder(&flow, 8).load(&Vector6::zeros(), &Vector3::new(0.0, speed, 0.0), 0.0);
    let drag = 0.5 * RHO * 1.0 * 2.0 * RADIUS_M * LENGTH_M * speed * speed;
    assert!((f[1] - drag).abs() < 1e-12 * drag, "{} vs {drag}", f[1]);
    assert!(f[0].abs() < 1e-12 && f[2].abs() < 1e-12);
    // Acting at mid-length: moment about the origin is x times the force, L/2 along x.
    assert!((f[5] - drag * LENGTH_M / 2.0).abs() < 1e-12);
}

#[test]
fn the_lift_at_the_shedding_peak_is_normal_to_the_link_and_the_flow() {
    let model = plant_sim::default_model();
    let flow = CylinderFlow::new(&model.arm.flow);
    let speed = 0.8;
    let (f, rate) = cylinder(&flow, 4).load(
        &Vector6::zeros(),
        &Vector3::new(0.0, speed, 0.0),
        std::f64::consts::FRAC_PI_2,
    );
    // The link sees v_n = -speed y; lift along x cross v_n = -speed z.
    let lift = 0.5 * RHO * 0.45 * 2.0 * RADIUS_M * LENGTH_M * speed * speed;
    assert!((f[2] + lift).abs() < 1e-12 * lift, "{} vs {}", f[2], -lift);
    // Shedding frequency St |v_n| / (2r), as a phase rate.
    let expected_rate = std::f64::consts::TAU * 0.2 * speed / (2.0 * RADIUS_M);
    assert!((rate - expected_rate).abs() < 1e-12 * expected_rate);
}

#[test]
fn a_spinning_link_feels_the_strip_integrated_drag_moment() {
    // Spinning about z at w in still water: moment -0.5 rho Cd 2r w|w| L^4 / 4 in the limit
    // of many strips (midpoint rule converges as 1/n^2).
    let model = plant_sim::default_model();
    let flow = CylinderFlow::new(&model.arm.flow);
    let w = 2.0;
    let exact = -0.5 * RHO * 1.0 * 2.0 * RADIUS_M * w * w * LENGTH_M.powi(4) / 4.0;
    let velocity = Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, w);
    let (f, _) = cylinder(&flow, 64).load(&velocity, &Vector3::zeros(), 0.0);
    assert!(((f[5] - exact) / exact).abs() < 1e-3, "{} vs {exact}", f[5]);
}

#[test]
fn the_drag_coefficient_falls_across_the_critical_range_per_table_1() {
    let model = plant_sim::default_model();
    let flow = CylinderFlow::new(&model.arm.flow);
    assert_eq!(flow.coefficients(1e5).drag, 1.0);
    assert!((flow.coefficients(3.5e5).drag - 0.7).abs() < 1e-12);
    assert_eq!(flow.coefficients(1e6).drag, 0.4);
    assert_eq!(flow.coefficients(1e6).strouhal, 0.28);
    assert_eq!(flow.coefficients(3e5).lift, 0.6);
}

#[test]
fn lambs_k_factors_match_the_sphere_and_a_slender_spheroid() {
    assert_eq!(lamb_k_factors(1.0), [0.5, 0.5, 0.0]);
    // Just short of a sphere the factors approach the sphere's.
    let near = lamb_k_factors(0.99);
    assert!((near[0] - 0.5).abs() < 0.01 && (near[1] - 0.5).abs() < 0.01 && near[2] < 0.01);
    // Lamb's table (Hydrodynamics, section 373) for a/b = 2: k1 = 0.210, k2 = 0.704,
    // k' = 0.240.
    let [k1, k2, kp] = lamb_k_factors(0.5);
    assert!((k1 - 0.210).abs() < 0.001, "{k1}");
    assert!((k2 - 0.704).abs() < 0.001, "{k2}");
    assert!((kp - 0.240).abs() < 0.001, "{kp}");
}
