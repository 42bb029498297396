//! The arm's links: geometry from the DH parameters, rigid inertia, added mass and
//! buoyancy of each cylinder, derived once from the model file.
//!
//! Link i's body frame `B_i` is DH frame i-1 turned by joint i (`Rz(theta_i)`): its origin is
//! on joint i's axis, its z axis is that axis, so the joint's motion subspace is the unit
//! angular z vector. The cylinder runs from the origin to `end = (a_i, 0, d_i)`, which is
//! where the DH transform `Rz(theta) Tz(d) Tx(a) Rx(alpha)` puts the next frame; the next
//! link's frame is `Trans(end) Rx(alpha_i) Rz(theta_{i+1})` in this one.

use crate::params::{LinkParams, WaterParams};
use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use crate::spatial::{rigid_inertia, rot_x, rot_z, Placement};

/// Derived link coefficients, all in the link's body frame.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkModel {
    /// Far end of the cylinder (next joint, or the end effector), m.
    pub end_m: Vector3<f64>,
    /// Unit vector along the cylinder.
    pub axis: Vector3<f64>,
    pub length_m: f64,
    pub radius_m: f64,
    pub mass_kg: f64,
    /// `pi r^2 L`, m^3.
    pub volume_m3: f64,
    /// Rigid spatial inertia about the frame origin.
    pub rigid_inertia: Matrix6<f64>,
    /// Added mass about the frame origin: in the cylinder's own frame (x along the axis, at
    /// its centre) `diag(ratio m, rho pi r^2 L, rho pi r^2 L, 0, rho pi r^2 L^3/12, same)`
    /// (Antonelli; Schjolberg), moved here with `X^T A X`.
    pub added_mass: Matrix6<f64>,
    /// The next frame's twist, `Rx(alpha)`.
    twist: Matrix3<f64>,
    theta_offset_rad: f64,
}

impl LinkModel {
    #[inline]
    pub fn new(p: &LinkParams, water: &WaterParams) -> Self {
        let rho = water.density_kg_m3;
        let end = Vector3::new(p.dh_a_m, 0.0, p.dh_d_m);
        let length = p.length_m();
        let axis = end / length;
        let r = p.radius_m;
        let m = p.mass_kg;
        // Cylinder frame: x along the axis, y and z completing a right-handed frame.
        let helper = if axis[2].abs() < 0.9 {
            Vector3::z()
        } else {
            Vector3::x()
        };
        let y = helper.cross(&axis).normalize();
        let z = axis.cross(&y);
        let cylinder_axes = Matrix3::from_columns(&[axis, y, z]);
        let centre = 0.5 * end;

        let axial = 0.5 * m * r * r;
        let transverse = m * (3.0 * r * r + length * length) / 12.0;
        let inertia_local = Matrix3::from_diagonal(&Vector3::new(axial, transverse, transverse));
        let inertia_body = cylinder_axes * inertia_local * cylinder_axes.transpose();
        let rigid = rigid_inertia(m, &centre, &inertia_body);

        let volume = std::f64::consts::PI * r * r * length;
        let displaced = rho * volume;
        let added_local = Matrix6::from_diagonal(&Vector6::new(
            p.axial_added_mass_ratio * displaced,
            displaced,
            displaced,
            0.0,
            displaced * length * length / 12.0,
            displaced * length * length / 12.0,
        ));
        let cylinder = Placement {
            rotation: cylinder_axes,
            position: centre,
        };
        let added = cylinder.inertia_to_parent(&added_local);

        Self {
            end_m: end,
            axis,
            length_m: length,
            radius_m: r,
            mass_kg: m,
            volume_m3: volume,
            rigid_inertia: rigid,
            added_mass: added,
            twist: rot_x(p.dh_alpha_rad),
            theta_offset_rad: p.dh_theta_offset_rad,
        }
    }

    /// Where the next link's frame sits in this one at the next joint's angle and offset.
    #[inline]
    pub fn child_placement(&self, next_joint_rad: f64, next_offset_rad: f64) -> Placement {
        Placement {
            rotation: self.twist * rot_z(next_joint_rad + next_offset_rad),
            position: self.end_m,
        }
    }

    /// Joint angle offset of this link's own joint, rad.
    #[inline]
    pub fn theta_offset_rad(&self) -> f64 {
        self.theta_offset_rad
    }

    /// Centre of the cylinder (centre of mass and of buoyancy), m.
    #[inline]
    pub fn centre_m(&self) -> Vector3<f64> {
        0.5 * self.end_m
    }
}
