//! A vehicle of one thruster model, written as a file, for the tests of one piece.

use std::path::Path;

use auvms_actuation::Actuation;

/// A one-thruster vehicle whose model is `model` (the lines of `[thruster_models.m]` other than
/// the limits and power curve).
pub fn one_thruster(model: &str) -> Actuation {
    let text = format!(
        "name = \"test\"\n\
         [thruster_models.m]\n{model}\n\
         forward_limit_n = 1000.0\nreverse_limit_n = 1000.0\n\
         power = {{ thrust_n = [-1000.0, 0.0, 1000.0], power_w = [500.0, 0.0, 500.0] }}\n\
         [[thrusters]]\nname = \"t\"\nmodel = \"m\"\nposition_m = [0.0, 0.0, 0.0]\n\
         direction = [1.0, 0.0, 0.0]\n"
    );
    Actuation::from_toml_str(&text, Path::new("test.toml")).expect("a valid test vehicle")
}
