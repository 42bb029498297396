//! The coupled 9-DOF AUVMS plant model (paper section 2, DESIGN.md section 6).
//!
//! Stages, each in its own module:
//! * [`spatial`]: 6-D motion and force vectors, transforms and inertias (Fossen order).
//! * [`kinematics`]: `J(eta)` with ZYX Euler angles.
//! * [`model`]: coefficients derived from the model file: the hull ([`model::vehicle`]: rigid
//!   body, equivalent-spheroid added mass, damping, restoring), the links ([`model::arm`]),
//!   the payload ([`model::payload`]).
//! * [`hydro`]: hull damping, links' strip drag and vortex-shedding lift (eqs. 6-8, Table 1).
//! * [`dynamics`]: `M(q)` by composite rigid bodies and the bias forces by recursive
//!   Newton-Euler, added mass inside `M`, Cholesky solve (eq. 1).
//! * [`current`]: the Gauss-Markov ocean current (eq. 5); [`disturbance`]: `tau_o` (eq. 9).
//! * [`integrator`]: RK4; [`simulator`]: one control period per `step`.
//! * [`simulate`]: open-loop runs written as CSV (`auvms-plant simulate`).
//! * [`params`]: the model file's parameters, with their units and allowed ranges.
//!
//! The plant process that serves this model over iceoryx2 is `auvms-plant` (crate
//! `auvms-plant`); this crate does no I/O beyond reading a model file.

pub mod current;
pub mod disturbance;
pub mod dynamics;
pub mod hydro;
pub mod integrator;
pub mod kinematics;
pub mod model;
pub mod params;
mod rng;
pub mod simulate;
pub mod simulator;
pub mod spatial;

use std::path::Path;

use auvms_config::ConfigError;

pub use model::AuvmsModel;
pub use params::ModelParams;
pub use simulator::{largest_b0, nominal_b0, PlantSnapshot, SimError, Simulator};

/// The default model file, embedded.
pub const DEFAULT_MODEL_TOML: &str = include_str!("../models/default.toml");
/// Name under which errors in the embedded default are reported.
const DEFAULT_MODEL_NAME: &str = "plant-sim/models/default.toml";

/// The embedded default model (`plant-sim/models/default.toml`, sources in `docs/model.md`).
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
