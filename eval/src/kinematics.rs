//! End-effector position from `q`, by the model's own frames and placements
//! (`AuvmsModel::placements`, `Placement::then`), so the report's end-effector error uses
//! exactly the arm the plant simulates.

use auvms_model::spatial::Placement;
use auvms_model::{AuvmsModel, ModelParams};
use ipc_types::CHANNELS;
use nalgebra::{Matrix3, Vector3};

/// The arm's geometry, derived once from a model.
pub struct EndEffector {
    model: AuvmsModel,
}

impl EndEffector {
    pub fn new(params: &ModelParams) -> Self {
        Self {
            model: AuvmsModel::new(params),
        }
    }

    /// Earth-frame (NED) position of the end effector (the far end of link 3), m.
    ///
    /// Composes the placements: the hull in NED (its attitude at its origin), the arm mount
    /// and each link in its parent, then link 3's far end in link 3.
    pub fn position_ned_m(&self, q: &[f64; CHANNELS]) -> [f64; 3] {
        let frames = self.model.frames(q);
        let hull = Placement {
            rotation: frames.body_to_ned,
            position: Vector3::new(q[0], q[1], q[2]),
        };
        let last_link = frames
            .placements
            .iter()
            .fold(hull, |to_ned, p| to_ned.then(p));
        let tip = Placement {
            rotation: Matrix3::identity(),
            position: self.model.links[self.model.links.len() - 1].end_m,
        };
        let p = last_link.then(&tip).position;
        [p.x, p.y, p.z]
    }
}
