//! The torques weight and buoyancy exert about the arm's joints: the joint entries of the
//! generalized gravity `G(q)` of the paper's eq. (1) (its eq. 4 per body), on the nominal model.
//!
//! The controller's safe command `hold` cancels these, so that a controller without states
//! holds the arm where it is instead of letting it fall (or float) under its net weight.

use nalgebra::Vector3;

use crate::bodies::payload::PayloadModel;
use crate::bodies::{AuvmsModel, LINKS};
use crate::mass::DOF;

impl AuvmsModel {
    /// The generalized force of weight and buoyancy about each joint at `q`, N m (positive
    /// along the joint's axis): link `j`'s net weight `(m_j - rho V_j) g` acts at its
    /// cylinder's centre (centre of mass and of buoyancy alike), the payload's at the end
    /// effector. Joint `i` carries every body beyond it. The torque that holds the arm at `q`
    /// is the negative of this.
    pub fn joint_restoring_torques(
        &self,
        q: &[f64; DOF],
        payload: Option<&PayloadModel>,
    ) -> [f64; LINKS] {
        let frames = self.frames(q);
        let rho = self.water.density_kg_m3;
        // Gravity in the hull's frame (NED z is down).
        let gravity =
            frames.body_to_ned.transpose() * Vector3::new(0.0, 0.0, self.water.gravity_m_s2);
        // Each link frame's origin (on its joint's axis) and rotation, in the hull's frame.
        let mut origin = [Vector3::zeros(); LINKS];
        let mut rotation = [frames.placements[0].rotation; LINKS];
        origin[0] = frames.placements[0].position;
        for j in 1..LINKS {
            origin[j] = origin[j - 1] + rotation[j - 1] * frames.placements[j].position;
            rotation[j] = rotation[j - 1] * frames.placements[j].rotation;
        }
        // Each body's net weight and where it acts.
        let mut loads = [(Vector3::zeros(), Vector3::zeros()); LINKS + 1];
        for (j, link) in self.links.iter().enumerate() {
            let centre = origin[j] + rotation[j] * link.centre_m();
            loads[j] = (centre, gravity * (link.mass_kg - rho * link.volume_m3));
        }
        if let Some(p) = payload {
            let at = origin[LINKS - 1] + rotation[LINKS - 1] * p.position_m;
            loads[LINKS] = (at, gravity * (p.mass_kg - rho * p.volume_m3));
        }
        std::array::from_fn(|i| {
            let axis = rotation[i] * Vector3::z();
            loads[i..]
                .iter()
                .map(|(at, force)| axis.dot(&(at - origin[i]).cross(force)))
                .sum()
        })
    }
}
