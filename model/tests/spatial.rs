//! Spatial algebra: the block inertia transform, and power kept across frames.

use auvms_model::spatial::{rigid_inertia, rot_x, rot_z, Placement};
use nalgebra::{Matrix3, Vector3, Vector6};

#[test]
fn the_block_inertia_transform_equals_the_full_congruence() {
    let inertia = rigid_inertia(
        2.5,
        &Vector3::new(0.1, -0.2, 0.3),
        &Matrix3::new(0.5, 0.01, 0.02, 0.01, 0.4, 0.03, 0.02, 0.03, 0.3),
    );
    let placement = Placement {
        rotation: rot_z(0.7) * rot_x(-1.1),
        position: Vector3::new(0.3, -0.1, 0.12),
    };
    let x = placement.motion_matrix();
    let full = x.transpose() * inertia * x;
    let blocks = placement.inertia_to_parent(&inertia);
    assert!((full - blocks).abs().max() < 1e-14);
}

#[test]
fn moving_a_force_to_the_parent_does_the_same_work_as_moving_the_motion_to_the_child() {
    // Power is frame-independent: f_child . (X m_parent) = (X* f_child) . m_parent.
    let placement = Placement {
        rotation: rot_x(0.4) * rot_z(-0.9),
        position: Vector3::new(-0.2, 0.5, 0.1),
    };
    let m = Vector6::new(0.3, -1.0, 0.2, 0.7, 0.1, -0.4);
    let f = Vector6::new(1.0, 2.0, -0.5, 0.3, -0.2, 0.9);
    let child_power = f.dot(&placement.motion_to_child(&m));
    let parent_power = placement.force_to_parent(&f).dot(&m);
    assert!((child_power - parent_power).abs() < 1e-14);
}
