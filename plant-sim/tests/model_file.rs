//! Model files: the embedded default is valid and a file overrides it; every kind of bad
//! file is refused with an error naming the file, the key and the allowed range.

use std::path::PathBuf;

use auvms_config::ConfigError;
use plant_sim::{load_model, DEFAULT_MODEL_TOML};

/// Writes `text` to a fresh file and loads it.
fn load(name: &str, text: &str) -> (PathBuf, Result<plant_sim::ModelParams, ConfigError>) {
    let dir = std::env::temp_dir().join(format!("auvms-model-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    let result = load_model(&path);
    (path, result)
}

/// The default file with the first occurrence of `from` replaced by `to`.
fn default_with(from: &str, to: &str) -> String {
    assert!(
        DEFAULT_MODEL_TOML.contains(from),
        "the default has no `{from}`"
    );
    DEFAULT_MODEL_TOML.replacen(from, to, 1)
}

/// Loads the edited default and checks the one-line error names the file, the key and
/// what is allowed.
fn assert_refused(name: &str, text: &str, key: &str, allowed: &str) {
    let (path, result) = load(name, text);
    let err = result.expect_err("a bad model must be refused").to_string();
    assert!(
        err.contains(&path.display().to_string()),
        "no file in: {err}"
    );
    assert!(err.contains(key), "no key `{key}` in: {err}");
    assert!(err.contains(allowed), "no `{allowed}` in: {err}");
    assert!(!err.contains('\n'), "not one line: {err}");
}

#[test]
fn the_embedded_default_model_is_valid() {
    let model = plant_sim::default_model();
    model.validate().unwrap();
    assert_eq!(model.vehicle.mass_kg, 60.0);
    assert_eq!(model.integrator.period_s, 1e-3);
}

#[test]
fn a_model_file_overrides_the_default() {
    let (_, result) = load("heavier", &default_with("mass_kg = 60.0", "mass_kg = 61.5"));
    assert_eq!(result.unwrap().vehicle.mass_kg, 61.5);
}

#[test]
fn an_unknown_key_is_refused_by_name() {
    let text = default_with(
        "drag_coefficient = 1.1",
        "drag_coefficient = 1.1\nbogus_gain = 2.0",
    );
    assert_refused("unknown", &text, "bogus_gain", "unknown field");
}

#[test]
fn a_missing_key_is_refused_by_name() {
    let text = default_with("drag_coefficient = 1.1", "");
    assert_refused("missing", &text, "drag_coefficient", "missing field");
}

#[test]
fn a_negative_mass_is_refused_with_its_range() {
    let text = default_with("mass_kg = 60.0", "mass_kg = -60.0");
    assert_refused(
        "negative-mass",
        &text,
        "vehicle.mass_kg",
        "allowed: a finite number in (",
    );
}

#[test]
fn a_negative_link_mass_is_refused_with_its_range() {
    let text = default_with("mass_kg = 4.2", "mass_kg = -4.2");
    assert_refused(
        "negative-link-mass",
        &text,
        "arm.links[0].mass_kg",
        "allowed",
    );
}

#[test]
fn a_negative_link_length_is_refused_with_its_range() {
    let text = default_with("dh_a_m = 0.29", "dh_a_m = -0.29");
    assert_refused("negative-length", &text, "arm.links[1].dh_a_m", "[0, 10]");
}

#[test]
fn a_link_of_zero_length_is_refused() {
    let text = default_with("dh_d_m = 0.17", "dh_d_m = 0.0");
    assert_refused(
        "zero-length",
        &text,
        "arm.links[0].dh_d_m",
        "positive length",
    );
}

#[test]
fn a_negative_radius_is_refused_with_its_range() {
    let text = default_with("radius_m = 0.032723830314082485", "radius_m = -0.03");
    assert_refused("negative-radius", &text, "arm.links[1].radius_m", "allowed");
}

#[test]
fn a_non_positive_definite_inertia_is_refused() {
    let text = default_with("[0.0, 0.0, 6.244]]", "[0.0, 0.0, -6.244]]");
    assert_refused(
        "indefinite",
        &text,
        "vehicle.inertia_kg_m2",
        "positive-definite",
    );
}

#[test]
fn an_asymmetric_inertia_is_refused() {
    let text = default_with("[[3.368, 0.0, 0.0]", "[[3.368, 0.5, 0.0]");
    assert_refused(
        "asymmetric",
        &text,
        "vehicle.inertia_kg_m2[0][1]",
        "symmetric",
    );
}

#[test]
fn an_inertia_no_mass_distribution_can_have_is_refused() {
    // Positive definite, but Ixx + Iyy < Izz.
    let text = default_with("[0.0, 0.0, 6.244]]", "[0.0, 0.0, 9.0]]");
    assert_refused(
        "unrealisable",
        &text,
        "vehicle.inertia_kg_m2",
        "triangle inequality",
    );
}

#[test]
fn a_nan_is_refused_by_key() {
    let text = default_with("gravity_m_s2 = 9.81", "gravity_m_s2 = nan");
    assert_refused(
        "nan",
        &text,
        "water.gravity_m_s2",
        "allowed: a finite number",
    );
}

#[test]
fn a_negative_density_is_refused_with_its_range() {
    let text = default_with("density_kg_m3 = 1025.0", "density_kg_m3 = -1.0");
    assert_refused(
        "negative-density",
        &text,
        "water.density_kg_m3",
        "[0, 2000]",
    );
}

#[test]
fn a_non_positive_damping_time_constant_is_refused() {
    let text = default_with("[5.0, 5.0, 5.0, 5.0]", "[5.0, 0.0, 5.0, 5.0]");
    assert_refused(
        "zero-time-constant",
        &text,
        "vehicle.linear_damping_time_constants_s[1]",
        "(0, inf]",
    );
}

#[test]
fn zero_substeps_are_refused() {
    let text = default_with("substeps = 1", "substeps = 0");
    assert_refused("zero-substeps", &text, "integrator.substeps", "[1, 1000]");
}

#[test]
fn an_arm_with_the_wrong_number_of_links_is_refused() {
    let cut = DEFAULT_MODEL_TOML.rfind("[[arm.links]]").unwrap();
    let tail = DEFAULT_MODEL_TOML[cut..].find("[integrator]").unwrap() + cut;
    let text = format!(
        "{}{}",
        &DEFAULT_MODEL_TOML[..cut],
        &DEFAULT_MODEL_TOML[tail..]
    );
    assert_refused("two-links", &text, "links", "3");
}

#[test]
fn an_unreadable_file_names_the_file() {
    let path = std::env::temp_dir().join("auvms-model-test-does-not-exist.toml");
    let err = load_model(&path).unwrap_err().to_string();
    assert!(
        err.contains("does-not-exist") && err.contains("cannot read"),
        "{err}"
    );
}
