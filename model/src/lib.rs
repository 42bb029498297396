//! The AUVMS's model as the controller and the simulator both need it: the parameters of a
//! model file, the bodies derived from them (hull, links, payload), the kinematics and the mass
//! matrix `M(q)` (paper section 2; parameters and their sources in docs/model.md).
//!
//! The simulator (`plant-sim`) adds what only a simulation needs: the bias forces, damping,
//! drag and lift, the current and the integrator. The controller evaluates a nominal copy of
//! this model (its own parameters, which may differ from the plant's) for the input gains of
//! its observers, and so never links the simulator.
//!
//! * [`params`]: the model file's parameters, with their units and allowed ranges.
//! * [`spatial`]: 6-D motion and force vectors, transforms and inertias (Fossen order).
//! * [`kinematics`]: `J(eta)` with ZYX Euler angles.
//! * [`bodies`]: coefficients derived from the model file: the hull ([`bodies::vehicle`]: rigid
//!   body, equivalent-spheroid added mass, damping, restoring), the links ([`bodies::arm`]),
//!   the payload ([`bodies::payload`]).
//! * [`flow`]: the links' cylinder flow coefficients (Table 1).
//! * [`mass`]: `M(q)` by composite rigid bodies, its `L D L^T` factor and input gains.

pub mod bodies;
pub mod flow;
pub mod kinematics;
pub mod mass;
pub mod params;
mod restoring;
pub mod spatial;

use std::path::Path;

use auvms_config::ConfigError;

pub use bodies::payload::PayloadModel;
pub use bodies::AuvmsModel;
pub use mass::{Matrix9, Vector9, DOF};
pub use params::ModelParams;

/// The default model file, embedded.
pub const DEFAULT_MODEL_TOML: &str = include_str!("../models/default.toml");
/// Name under which errors in the embedded default are reported.
const DEFAULT_MODEL_NAME: &str = "model/models/default.toml";

/// The embedded default model (`model/models/default.toml`, sources in `docs/model.md`).
pub fn default_model() -> ModelParams {
    parse_model(DEFAULT_MODEL_TOML, Path::new(DEFAULT_MODEL_NAME))
        .unwrap_or_else(|e| panic!("the embedded default model is invalid: {e}"))
}

/// Reads and validates a model file; the error names the file, the key and the allowed range.
pub fn load_model(path: &Path) -> Result<ModelParams, ConfigError> {
    let model: ModelParams = auvms_config::load_toml(path)?;
    model.validate().map_err(|e| e.in_file(path))?;
    Ok(model)
}

/// Parses and validates model text (`path` names it in errors).
pub fn parse_model(text: &str, path: &Path) -> Result<ModelParams, ConfigError> {
    let model: ModelParams = auvms_config::parse_toml(text, path)?;
    model.validate().map_err(|e| e.in_file(path))?;
    Ok(model)
}
