//! Hydrodynamic loads that are not added mass: the hull's linear plus quadratic damping and
//! the links' strip-integrated drag and vortex-shedding lift (paper eqs. 6-8, Table 1).

use nalgebra::{Vector3, Vector6};

use auvms_model::bodies::vehicle::VehicleModel;
pub use auvms_model::flow::{CylinderFlow, FlowCoefficients};
use auvms_model::spatial::{ang, join, lin};

/// Hull damping on the velocity relative to the water, body frame:
/// `-(D_L + D_Q |nu_r|) nu_r` (paper eq. 6, linear skin friction plus quadratic drag).
pub fn vehicle_damping(vehicle: &VehicleModel, nu_r: &Vector6<f64>) -> Vector6<f64> {
    let mut f = Vector6::zeros();
    for i in 0..6 {
        f[i] =
            -(vehicle.linear_damping[i] + vehicle.quadratic_damping[i] * nu_r[i].abs()) * nu_r[i];
    }
    f
}

/// One cylinder in cross-flow, integrated over strips along its axis.
pub struct StripCylinder<'a> {
    pub flow: &'a CylinderFlow,
    pub axis: Vector3<f64>,
    pub length_m: f64,
    pub radius_m: f64,
    pub strips: usize,
    pub density_kg_m3: f64,
    pub kinematic_viscosity_m2_s: f64,
}

impl StripCylinder<'_> {
    /// Drag and lift on the cylinder, as a spatial force about the frame origin, and the rate
    /// of its vortex-shedding phase.
    ///
    /// `velocity` is the body's spatial velocity, `water_m_s` the water's velocity, both in
    /// the body frame; `shedding_phase_rad` the phase of the lift oscillation. Per strip of
    /// length dx with normal relative velocity `v_n`:
    /// drag `-0.5 rho C_D (2r) |v_n| v_n dx` (eq. 6) and lift
    /// `0.5 rho C_L (2r) |v_n|^2 sin(phase) dx` along `axis x v_n / |v_n|` (eq. 7), normal to
    /// the link and the flow. The phase turns at the shedding frequency `St |v_n| / (2r)` of
    /// the middle strip.
    pub fn load(
        &self,
        velocity: &Vector6<f64>,
        water_m_s: &Vector3<f64>,
        shedding_phase_rad: f64,
    ) -> (Vector6<f64>, f64) {
        let axis = self.axis;
        // Along the axis the relative velocity is affine in the strip's position s:
        // v_rel(s) = (v0 - v_c) + s (w x axis), and w x axis is already normal to the axis,
        // so v_n(s) = n0 + s n1 and axis x v_n(s) = axis x n0 + s axis x n1.
        let base = lin(velocity) - water_m_s;
        let n0 = base - axis * axis.dot(&base);
        let n1 = ang(velocity).cross(&axis);
        let (t0, t1) = (axis.cross(&n0), axis.cross(&n1));
        let diameter = 2.0 * self.radius_m;
        let reynolds_per_speed = diameter / self.kinematic_viscosity_m2_s;
        let dx = self.length_m / self.strips as f64;
        let q_per_speed = 0.5 * self.density_kg_m3 * diameter * dx;
        // Each strip's force is `q_per_speed |v_n| (-C_D v_n + C_L sin(phase) axis x v_n)` with
        // `v_n = n0 + s n1`: only the scalars `|v_n| C` vary along the link, so the loop sums
        // their zeroth to second moments in s, and the force and first moment
        // `sum s F(s)` follow from six 3-vector products after it.
        let (mut drag0, mut drag1, mut drag2) = (0.0, 0.0, 0.0);
        let (mut lift0, mut lift1, mut lift2) = (0.0, 0.0, 0.0);
        // In chunks: first every strip's speed (branch-free, so the square roots vectorise),
        // then the coefficients and the sums.
        const CHUNK: usize = 16;
        let mut first = 0;
        while first < self.strips {
            let count = (self.strips - first).min(CHUNK);
            let mut position = [0.0; CHUNK];
            let mut speed = [0.0; CHUNK];
            for k in 0..count {
                let s = ((first + k) as f64 + 0.5) * dx;
                position[k] = s;
                speed[k] = (n0 + n1 * s).norm();
            }
            for k in 0..count {
                let (s, speed) = (position[k], speed[k]);
                if speed == 0.0 {
                    continue;
                }
                let c = self.flow.coefficients(speed * reynolds_per_speed);
                let (drag, lift) = (speed * c.drag, speed * c.lift);
                drag0 += drag;
                drag1 += drag * s;
                drag2 += drag * s * s;
                lift0 += lift;
                lift1 += lift * s;
                lift2 += lift * s * s;
            }
            first += count;
        }
        let drag_gain = -q_per_speed;
        let lift_gain = q_per_speed * shedding_phase_rad.sin();
        let force = (n0 * drag0 + n1 * drag1) * drag_gain + (t0 * lift0 + t1 * lift1) * lift_gain;
        // The moment about the origin is axis x (sum of s F).
        let first_moment =
            (n0 * drag1 + n1 * drag2) * drag_gain + (t0 * lift1 + t1 * lift2) * lift_gain;
        let mid_speed = (n0 + n1 * (0.5 * self.length_m)).norm();
        let st = self
            .flow
            .coefficients(mid_speed * reynolds_per_speed)
            .strouhal;
        let phase_rate = std::f64::consts::TAU * st * mid_speed / diameter;
        (join(&force, &axis.cross(&first_moment)), phase_rate)
    }
}
