//! `M(q)` is symmetric positive definite everywhere the model is meant to go.

use nalgebra::SymmetricEigen;
use plant_sim::AuvmsModel;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

const CONFIGURATIONS: usize = 1000;
/// Pitch stays away from the Euler-angle singularity at +-90 degrees.
const MAX_PITCH_RAD: f64 = 1.3;

#[test]
fn mass_matrix_is_symmetric_positive_definite_on_random_configurations() {
    let params = plant_sim::default_model();
    let model = AuvmsModel::new(&params);
    let payload = model.payload(3.25, 2700.0);
    // Seeded, so the configurations are the same on every run.
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    let pi = std::f64::consts::PI;
    for n in 0..CONFIGURATIONS {
        let q = [
            rng.random_range(-50.0..50.0),
            rng.random_range(-50.0..50.0),
            rng.random_range(-50.0..50.0),
            rng.random_range(-pi..pi),
            rng.random_range(-MAX_PITCH_RAD..MAX_PITCH_RAD),
            rng.random_range(-pi..pi),
            rng.random_range(-pi..pi),
            rng.random_range(-pi..pi),
            rng.random_range(-pi..pi),
        ];
        let with_payload = n % 2 == 1;
        let m = model.mass_matrix(&q, with_payload.then_some(&payload));
        let scale = m.abs().max();
        let asymmetry = (m - m.transpose()).abs().max();
        assert!(
            asymmetry <= 1e-12 * scale,
            "q = {q:?}: asymmetry {asymmetry}"
        );
        let eigen = SymmetricEigen::new(m);
        let smallest = eigen.eigenvalues.min();
        assert!(smallest > 0.0, "q = {q:?}: smallest eigenvalue {smallest}");
        assert!(m.cholesky().is_some(), "q = {q:?}: Cholesky failed");
    }
}

#[test]
fn joint_inertia_seen_by_the_last_joint_is_that_of_the_last_link_about_its_joint() {
    // In vacuum the last joint's diagonal entry is exactly the last link's inertia about the
    // joint axis: m (3 r^2 + L^2) / 12 + m (L / 2)^2.
    let mut params = plant_sim::default_model();
    params.water.density_kg_m3 = 0.0;
    let model = AuvmsModel::new(&params);
    let link = &params.arm.links[2];
    let (m, r, l) = (link.mass_kg, link.radius_m, link.length_m());
    let expected = m * (3.0 * r * r + l * l) / 12.0 + m * (l / 2.0).powi(2);
    let got = model.mass_matrix(&[0.0; 9], None)[(8, 8)];
    assert!((got - expected).abs() < 1e-12, "{got} vs {expected}");
}
