//! A payload held rigidly at the end effector: a solid sphere with its own mass, buoyancy,
//! added mass and drag.

use crate::params::WaterParams;
use nalgebra::{Matrix3, Matrix6, Vector3};

use super::arm::LinkModel;
use super::BodyInertia;
use crate::spatial::rigid_inertia;

/// Added mass of a sphere as a fraction of its displaced mass (potential flow).
const SPHERE_ADDED_MASS_RATIO: f64 = 0.5;
/// Drag coefficient of a sphere at subcritical Reynolds number.
const SPHERE_DRAG_COEFFICIENT: f64 = 0.47;

/// Derived payload coefficients in the last link's frame.
#[derive(Debug, Clone, PartialEq)]
pub struct PayloadModel {
    pub mass_kg: f64,
    /// `m / density`, m^3.
    pub volume_m3: f64,
    pub radius_m: f64,
    /// Where it is held (the end effector) in the last link's frame, m.
    pub position_m: Vector3<f64>,
    pub rigid_inertia: Matrix6<f64>,
    pub added_mass: Matrix6<f64>,
    /// `0.5 rho Cd pi r^2`, N s^2/m^2.
    pub drag_factor: f64,
    /// The last link's inertias with the payload's added.
    pub(crate) last_link_with_payload: BodyInertia,
}

impl PayloadModel {
    /// Held at `link`'s far end.
    pub fn new(mass_kg: f64, density_kg_m3: f64, water: &WaterParams, link: &LinkModel) -> Self {
        let at: Vector3<f64> = link.end_m;
        let volume = mass_kg / density_kg_m3;
        let radius = (3.0 * volume / (4.0 * std::f64::consts::PI)).cbrt();
        let inertia = Matrix3::identity() * (0.4 * mass_kg * radius * radius);
        let added = SPHERE_ADDED_MASS_RATIO * water.density_kg_m3 * volume;
        let rigid = rigid_inertia(mass_kg, &at, &inertia);
        let added = rigid_inertia(added, &at, &Matrix3::zeros());
        Self {
            mass_kg,
            volume_m3: volume,
            radius_m: radius,
            position_m: at,
            rigid_inertia: rigid,
            added_mass: added,
            last_link_with_payload: BodyInertia::new(
                link.rigid_inertia + rigid,
                link.added_mass + added,
            ),
            drag_factor: 0.5
                * water.density_kg_m3
                * SPHERE_DRAG_COEFFICIENT
                * std::f64::consts::PI
                * radius
                * radius,
        }
    }
}
