//! The end effector's position from the model's frames.

use auvms_eval::kinematics::EndEffector;
use auvms_model::AuvmsModel;
use nalgebra::Vector3;

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[test]
fn moving_the_vehicle_moves_the_end_effector_by_the_same_amount() {
    let ee = EndEffector::new(&auvms_model::default_model());
    let mut q = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.5, 0.3];
    let before = ee.position_ned_m(&q);
    q[0] += 2.0;
    q[2] -= 1.0;
    let after = ee.position_ned_m(&q);
    assert!((after[0] - before[0] - 2.0).abs() < 1e-12);
    assert!((after[2] - before[2] + 1.0).abs() < 1e-12);
}

#[test]
fn turning_joint_one_keeps_the_end_effector_on_a_circle_about_the_mount() {
    let ee = EndEffector::new(&auvms_model::default_model());
    let mount = auvms_model::default_model().arm.mount_position_m;
    let at = |th1: f64| ee.position_ned_m(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, th1, 0.4, 0.2]);
    let radius = |p: [f64; 3]| ((p[0] - mount[0]).powi(2) + (p[1] - mount[1]).powi(2)).sqrt();
    let (a, b) = (at(0.0), at(1.3));
    assert!((radius(a) - radius(b)).abs() < 1e-12);
    assert!(
        (a[2] - b[2]).abs() < 1e-12,
        "joint 1 turns about the body z axis"
    );
    assert!(distance(a, b) > 0.05, "the end effector moved");
}

#[test]
fn the_composed_placements_are_the_frames_chained_by_hand() {
    let model = AuvmsModel::new(&auvms_model::default_model());
    let ee = EndEffector::new(&auvms_model::default_model());
    let q = [0.3, -0.2, 1.1, 0.1, -0.05, 2.0, 0.7, -0.4, 0.9];
    let frames = model.frames(&q);
    let mut p = Vector3::new(q[0], q[1], q[2]);
    for (to_ned, placement) in frames.to_ned.iter().zip(&frames.placements) {
        p += to_ned * placement.position;
    }
    p += frames.to_ned[3] * model.links[2].end_m;
    assert_eq!(ee.position_ned_m(&q), [p.x, p.y, p.z], "bit for bit");
}
