//! The coupled 9-DOF AUVMS plant model (paper section 2, docs/model.md).
//!
//! The model itself (parameters, bodies, kinematics, the mass matrix) is crate `auvms-model`,
//! which the controller shares; it is re-exported here under its old paths. This crate adds:
//! * [`hydro`]: hull damping, links' strip drag and vortex-shedding lift (eqs. 6-8, Table 1).
//! * [`dynamics`]: the bias forces by recursive Newton-Euler, with `M(q)` from `auvms-model`
//!   (added mass inside `M`), `L D L^T` solve (eq. 1).
//! * [`current`]: the Gauss-Markov ocean current (eq. 5); [`disturbance`]: `tau_o` (eq. 9).
//! * [`actuators`]: the vehicle's thrusters and joint drives (scenario `[actuation]`).
//! * [`integrator`]: RK4; [`simulator`]: one control period per `step`.
//! * [`simulate`]: open-loop runs written as CSV (`auvms-plant simulate`).
//!
//! The plant process that serves this model over iceoryx2 is `auvms-plant` (crate
//! `auvms-plant`); this crate does no I/O beyond reading a model file.

pub mod actuators;
pub mod current;
pub mod disturbance;
pub mod dynamics;
pub mod hydro;
pub mod integrator;
pub mod simulate;
pub mod simulator;

pub use auvms_model::bodies as model;
pub use auvms_model::{default_model, load_model, parse_model, DEFAULT_MODEL_TOML};
pub use auvms_model::{kinematics, params, spatial};

pub use model::AuvmsModel;
pub use params::ModelParams;
pub use simulator::{largest_b0, nominal_b0, PlantSnapshot, SimError, Simulator};
