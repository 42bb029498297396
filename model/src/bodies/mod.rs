//! The AUVMS as a set of bodies: the vehicle hull (body 0) and three links (bodies 1-3),
//! with every coefficient derived once from [`ModelParams`]. The mass matrix is in
//! [`crate::mass`]; the simulator's equations of motion build on both.

pub mod arm;
pub mod payload;
pub mod vehicle;

use crate::params::{ModelParams, WaterParams};
use nalgebra::{Matrix6, Vector3};

use crate::flow::CylinderFlow;
use arm::LinkModel;
use payload::PayloadModel;
use vehicle::VehicleModel;

/// Number of links.
pub const LINKS: usize = 3;

/// The derived model: what the dynamics needs, nothing that changes during a run.
#[derive(Debug, Clone, PartialEq)]
pub struct AuvmsModel {
    pub vehicle: VehicleModel,
    pub links: [LinkModel; LINKS],
    /// Arm base (joint 1's axis origin) in the body frame, m.
    pub mount_m: Vector3<f64>,
    pub flow: CylinderFlow,
    pub water: WaterParams,
    pub strips_per_link: usize,
    /// Per body (hull, links): rigid inertia, added mass, and their sum, in the body frame.
    pub(crate) inertia: [BodyInertia; LINKS + 1],
}

/// A body's inertias in its own frame, kept together so the dynamics can borrow them.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyInertia {
    pub rigid: Matrix6<f64>,
    pub added: Matrix6<f64>,
    pub total: Matrix6<f64>,
}

impl BodyInertia {
    #[inline]
    pub fn new(rigid: Matrix6<f64>, added: Matrix6<f64>) -> Self {
        Self {
            rigid,
            added,
            total: rigid + added,
        }
    }
}

impl AuvmsModel {
    /// Derives the coefficients; `params` should have passed [`ModelParams::validate`].
    #[inline]
    pub fn new(params: &ModelParams) -> Self {
        let water = params.water.clone();
        let links = [0, 1, 2].map(|i| LinkModel::new(&params.arm.links[i], &water));
        let vehicle = VehicleModel::new(&params.vehicle, &water);
        let inertia = [
            BodyInertia::new(vehicle.rigid_inertia, vehicle.added_mass),
            BodyInertia::new(links[0].rigid_inertia, links[0].added_mass),
            BodyInertia::new(links[1].rigid_inertia, links[1].added_mass),
            BodyInertia::new(links[2].rigid_inertia, links[2].added_mass),
        ];
        Self {
            vehicle,
            inertia,
            links,
            mount_m: Vector3::from(params.arm.mount_position_m),
            flow: CylinderFlow::new(&params.arm.flow),
            water,
            strips_per_link: params.arm.strips_per_link,
        }
    }

    /// A payload of `mass_kg` and `density_kg_m3` held at this model's end effector.
    #[inline]
    pub fn payload(&self, mass_kg: f64, density_kg_m3: f64) -> PayloadModel {
        PayloadModel::new(mass_kg, density_kg_m3, &self.water, &self.links[LINKS - 1])
    }

    /// Inertias of body `i` (0 the hull), the payload counted with the last link.
    #[inline]
    pub fn body_inertia<'a>(
        &'a self,
        i: usize,
        payload: Option<&'a PayloadModel>,
    ) -> &'a BodyInertia {
        match payload {
            Some(p) if i == LINKS => &p.last_link_with_payload,
            _ => &self.inertia[i],
        }
    }
}
