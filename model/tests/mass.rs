//! The mass matrix: its input gains, its block congruence, its rigid part without water.

use auvms_model::bodies::LINKS;
use auvms_model::mass::q_to_quasi;
use auvms_model::{AuvmsModel, DOF};

#[test]
fn the_inverse_diagonal_matches_a_general_inverse() {
    let model = AuvmsModel::new(&auvms_model::default_model());
    let q = [0.3, -1.0, 2.0, 0.1, -0.2, 0.7, 1.0, 0.5, 0.35];
    let payload = model.payload(3.25, 2700.0);
    let m = model.mass_matrix(&q, Some(&payload));
    let inverse = m.try_inverse().expect("M is invertible");
    let gains = model
        .input_gains(&q, Some(&payload))
        .expect("M is positive definite");
    for (i, gain) in gains.iter().enumerate() {
        let relative = (gain - inverse[(i, i)]).abs() / inverse[(i, i)];
        assert!(
            relative < 1e-12,
            "channel {i}: {gain} against {}",
            inverse[(i, i)]
        );
    }
}

#[test]
fn the_block_congruence_equals_the_dense_products_bit_for_bit() {
    let model = AuvmsModel::new(&auvms_model::default_model());
    let payload = model.payload(3.25, 2700.0);
    use rand::{RngExt, SeedableRng};
    // A seeded spread of configurations, attitudes up to +-1.2 rad.
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(0x9e37_79b9_7f4a_7c15);
    let mut next = || rng.random_range(-1.0..1.0);
    for k in 0..2000 {
        let q: [f64; DOF] = std::array::from_fn(|i| match i {
            0..=2 => 5.0 * next(),
            3..=5 => 1.2 * next(),
            _ => 3.0 * next(),
        });
        let held = (k % 2 == 0).then_some(&payload);
        let frames = model.frames(&q);
        let t_inv = q_to_quasi(&frames);
        let dense = t_inv.transpose() * model.mass_matrix_quasi(&frames.placements, held) * t_inv;
        let blocks = model.mass_matrix(&q, held);
        for (x, y) in dense.iter().zip(blocks.iter()) {
            assert!(x == y, "{q:?}: {x} against {y}");
        }
    }
}

#[test]
fn without_water_the_mass_matrix_is_the_rigid_bodies_alone() {
    let mut params = auvms_model::default_model();
    params.water.density_kg_m3 = 0.0;
    let model = AuvmsModel::new(&params);
    let payload = model.payload(3.25, 2700.0);
    for i in 0..=LINKS {
        let body = model.body_inertia(i, Some(&payload));
        assert_eq!(
            body.added.abs().max(),
            0.0,
            "body {i} has added mass at density 0"
        );
        assert_eq!(body.total, body.rigid, "body {i}");
    }
}

#[test]
fn a_non_finite_configuration_has_no_input_gains() {
    let model = AuvmsModel::new(&auvms_model::default_model());
    let mut q = [0.0; DOF];
    q[7] = f64::NAN;
    assert!(model.input_gains(&q, None).is_none());
}
