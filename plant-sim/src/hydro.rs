//! Hydrodynamic loads that are not added mass: the hull's linear plus quadratic damping and
//! the links' strip-integrated drag and vortex-shedding lift (paper eqs. 6-8, Table 1).

use ipc_types::model::CylinderFlowParams;
use nalgebra::{Vector3, Vector6};

use crate::model::vehicle::VehicleModel;
use crate::spatial::{ang, join, lin};

/// Paper Table 1 as a function of the Reynolds number.
#[derive(Debug, Clone, PartialEq)]
pub struct CylinderFlow {
    p: CylinderFlowParams,
}

/// Cylinder coefficients at one Reynolds number.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlowCoefficients {
    pub drag: f64,
    pub lift: f64,
    pub strouhal: f64,
}

impl CylinderFlow {
    pub fn new(p: &CylinderFlowParams) -> Self {
        Self { p: p.clone() }
    }

    /// Subcritical, critical (C_D falling linearly from the subcritical to the
    /// transcritical value: the drag crisis) or transcritical flow.
    pub fn coefficients(&self, reynolds: f64) -> FlowCoefficients {
        let p = &self.p;
        if reynolds < p.subcritical_reynolds_max {
            FlowCoefficients {
                drag: p.drag_coefficient_subcritical,
                lift: p.lift_coefficient_subcritical,
                strouhal: p.strouhal_number_subcritical,
            }
        } else if reynolds < p.critical_reynolds_max {
            let s = (reynolds - p.subcritical_reynolds_max)
                / (p.critical_reynolds_max - p.subcritical_reynolds_max);
            FlowCoefficients {
                drag: p.drag_coefficient_subcritical
                    + s * (p.drag_coefficient_transcritical - p.drag_coefficient_subcritical),
                lift: p.lift_coefficient_supercritical,
                strouhal: p.strouhal_number_subcritical,
            }
        } else {
            FlowCoefficients {
                drag: p.drag_coefficient_transcritical,
                lift: p.lift_coefficient_supercritical,
                strouhal: p.strouhal_number_transcritical,
            }
        }
    }
}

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
        let (v0, w) = (lin(velocity), ang(velocity));
        let diameter = 2.0 * self.radius_m;
        let dx = self.length_m / self.strips as f64;
        let sin_phase = shedding_phase_rad.sin();
        let mut force = Vector3::zeros();
        let mut moment = Vector3::zeros();
        for k in 0..self.strips {
            let s = (k as f64 + 0.5) * dx;
            let point = self.axis * s;
            let v_rel = v0 + w.cross(&point) - water_m_s;
            let v_n = v_rel - self.axis * self.axis.dot(&v_rel);
            let speed = v_n.norm();
            if speed == 0.0 {
                continue;
            }
            let c = self
                .flow
                .coefficients(speed * diameter / self.kinematic_viscosity_m2_s);
            let q = 0.5 * self.density_kg_m3 * diameter * dx * speed;
            let strip_force = -q * c.drag * v_n + q * c.lift * sin_phase * self.axis.cross(&v_n);
            force += strip_force;
            moment += point.cross(&strip_force);
        }
        let mid = self.axis * (0.5 * self.length_m);
        let v_rel = v0 + w.cross(&mid) - water_m_s;
        let speed = (v_rel - self.axis * self.axis.dot(&v_rel)).norm();
        let st = self
            .flow
            .coefficients(speed * diameter / self.kinematic_viscosity_m2_s)
            .strouhal;
        let phase_rate = std::f64::consts::TAU * st * speed / diameter;
        (join(&force, &moment), phase_rate)
    }
}
