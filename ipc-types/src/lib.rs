//! The only contract between the AUVMS processes.
//!
//! * [`messages`]: the `#[repr(C)]` zero-copy messages that cross iceoryx2 shared memory
//!   (`PlantState`, `ControlCommand`, `Telemetry`) and the protocol version they carry.
//! * [`service`]: the service-name scheme, `{prefix}/plant/state` and friends.
//! * [`model`]: the plant's physical parameters, read from a TOML model file.
//! * [`scenario`]: what a run is (initial state, reference, payload, current, disturbance),
//!   read from a TOML scenario file by both the plant and the controller.
//!
//! Nothing here has logic beyond validation: the physics lives in `plant-sim`, the control
//! laws in `auvms-daemon`.

pub mod messages;
pub mod model;
pub mod scenario;
pub mod service;
mod toml_file;

pub use messages::{
    CommandMode, ControlCommand, Header, HeaderError, PlantState, StateFlags, Telemetry,
    TickTiming, CHANNELS, PROTOCOL_VERSION,
};
pub use model::ModelParams;
pub use service::{ServiceNameError, ServiceNames};
pub use toml_file::{
    check_count, check_positive, check_range, load_toml, parse_toml, ConfigError, ConfigFile,
};
