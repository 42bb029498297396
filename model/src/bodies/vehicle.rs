//! The vehicle hull: rigid body, added mass, damping and restoring coefficients, derived
//! once from the model file.
//!
//! The body frame's origin is the centre of gravity and the centre of the equivalent
//! spheroid, so `M_RB = diag(m, m, m, I)` and the added mass is diagonal there.

use crate::params::{VehicleParams, WaterParams};
use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use crate::spatial::rigid_inertia;

/// The density the linear-damping time constants are stated for; the skin friction they
/// stand for scales with the fluid's density.
pub const REFERENCE_DENSITY_KG_M3: f64 = 1025.0;

/// A spheroid flatter than this (b / a) is treated as a sphere.
const SPHERE_ASPECT: f64 = 0.999;

/// Derived vehicle coefficients.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleModel {
    /// `M_RB` about the origin (Fossen eq. 3.44).
    pub rigid_inertia: Matrix6<f64>,
    /// `M_A`, the equivalent prolate spheroid's added mass (Fossen 2021 section 8.4.2).
    pub added_mass: Matrix6<f64>,
    /// Lamb's k-factors `[k1, k2, k']` of the equivalent spheroid.
    pub lamb_factors: [f64; 3],
    /// Semi-axes `[a, b]` of the equivalent spheroid, m.
    pub spheroid_semi_axes_m: [f64; 2],
    /// Linear damping `D_L` (diagonal), N s/m and N m s/rad.
    pub linear_damping: Vector6<f64>,
    /// Quadratic damping `D_Q` (diagonal, force `D_Q,i |nu_i| nu_i`), N s^2/m^2, N m s^2/rad^2.
    pub quadratic_damping: Vector6<f64>,
    /// Weight `W = m g`, N.
    pub weight_n: f64,
    /// Buoyancy `B = rho g V`, N.
    pub buoyancy_n: f64,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Displaced volume, m^3.
    pub displaced_volume_m3: f64,
    /// Centre of buoyancy in the body frame, m.
    pub center_of_buoyancy_m: Vector3<f64>,
}

impl VehicleModel {
    pub fn new(p: &VehicleParams, water: &WaterParams) -> Self {
        let rho = water.density_kg_m3;
        let g = water.gravity_m_s2;
        let inertia = Matrix3::from_fn(|r, c| p.inertia_kg_m2[r][c]);
        let rigid = rigid_inertia(p.mass_kg, &Vector3::zeros(), &inertia);

        // Equivalent prolate spheroid: the hull's length, the hull's displaced volume.
        let a = 0.5 * p.size_m[0];
        let b = (3.0 * p.displaced_volume_m3 / (4.0 * std::f64::consts::PI * a)).sqrt();
        let fluid_mass = rho * p.displaced_volume_m3;
        let fluid_iy = fluid_mass * (a * a + b * b) / 5.0;
        let [k1, k2, k_prime] = lamb_k_factors(b / a);
        let added = Matrix6::from_diagonal(&Vector6::new(
            fluid_mass * k1,
            fluid_mass * k2,
            fluid_mass * k2,
            // Scaled by the displaced water's mass over the hull's, so that it is zero without
            // water and unchanged for a neutrally buoyant hull.
            p.roll_added_inertia_ratio * inertia[(0, 0)] * fluid_mass / p.mass_kg,
            k_prime * fluid_iy,
            k_prime * fluid_iy,
        ));

        let weight = p.mass_kg * g;
        let buoyancy = rho * g * p.displaced_volume_m3;
        let cb = Vector3::from(p.center_of_buoyancy_m);
        // Metacentric height for roll and pitch: CG (origin) below CB by -z_B.
        let bg_z = (-cb[2]).max(0.0);
        let m_ii = |i: usize| rigid[(i, i)] + added[(i, i)];
        let natural_frequency = |i: usize| (weight * bg_z / m_ii(i)).sqrt();
        let [t_surge, t_sway, t_heave, t_yaw] = p.linear_damping_time_constants_s;
        let [zeta_roll, zeta_pitch] = p.roll_pitch_damping_ratios;
        let density_scale = rho / REFERENCE_DENSITY_KG_M3;
        // Time-constant method (remus100.py): D_ii = M_ii / T_i, and 2 zeta w M_ii in roll
        // and pitch; 1 / inf = 0 switches a DOF's linear damping off.
        let linear = Vector6::new(
            m_ii(0) / t_surge,
            m_ii(1) / t_sway,
            m_ii(2) / t_heave,
            2.0 * zeta_roll * natural_frequency(3) * m_ii(3),
            2.0 * zeta_pitch * natural_frequency(4) * m_ii(4),
            m_ii(5) / t_yaw,
        ) * density_scale;

        // Quadratic drag 0.5 rho Cd A on each face's projected area; in rotation the same
        // strip drag integrated over both projections that sweep: for yaw the y-projection
        // (length L, height h) sweeps with lever x in [-L/2, L/2] and gives
        // 0.5 rho Cd h L^4 / 32, the x-projection likewise with W.
        let [l, w, h] = p.size_m;
        let q = 0.5 * rho * p.drag_coefficient;
        let quadratic = Vector6::new(
            q * w * h,
            q * l * h,
            q * l * w,
            q * l * (h.powi(4) + w.powi(4)) / 32.0,
            q * w * (h.powi(4) + l.powi(4)) / 32.0,
            q * h * (l.powi(4) + w.powi(4)) / 32.0,
        );

        Self {
            rigid_inertia: rigid,
            added_mass: added,
            lamb_factors: [k1, k2, k_prime],
            spheroid_semi_axes_m: [a, b],
            linear_damping: linear,
            quadratic_damping: quadratic,
            weight_n: weight,
            buoyancy_n: buoyancy,
            mass_kg: p.mass_kg,
            displaced_volume_m3: p.displaced_volume_m3,
            center_of_buoyancy_m: cb,
        }
    }
}

/// Lamb's k-factors `[k1, k2, k']` of a prolate spheroid with aspect ratio `b / a`
/// (Fossen 2021 eqs. 8.157-8.160; Imlay 1961). A sphere (or anything rounder) gets
/// `[0.5, 0.5, 0]`.
pub fn lamb_k_factors(aspect: f64) -> [f64; 3] {
    if aspect >= SPHERE_ASPECT {
        return [0.5, 0.5, 0.0];
    }
    let e2 = 1.0 - aspect * aspect;
    let e = e2.sqrt();
    let log_term = ((1.0 + e) / (1.0 - e)).ln();
    let alpha0 = 2.0 * (1.0 - e2) / (e2 * e) * (0.5 * log_term - e);
    let beta0 = 1.0 / e2 - (1.0 - e2) / (2.0 * e2 * e) * log_term;
    let k1 = alpha0 / (2.0 - alpha0);
    let k2 = beta0 / (2.0 - beta0);
    let k_prime =
        e2 * e2 * (beta0 - alpha0) / ((2.0 - e2) * (2.0 * e2 - (2.0 - e2) * (beta0 - alpha0)));
    [k1, k2, k_prime]
}
