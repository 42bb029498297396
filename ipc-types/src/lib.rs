//! The only contract between the AUVMS processes.
//!
//! * [`messages`]: the `#[repr(C)]` zero-copy messages that cross iceoryx2 shared memory
//!   (`PlantState`, `ControlCommand`, `Telemetry`, `ExternalReference`) and the protocol version they carry.
//! * [`control`]: the request and response of the controller's control service
//!   (`auvms ctl`).
//! * [`service`]: the service-name scheme, `{prefix}/plant/state` and friends.
//!
//! Nothing here has logic beyond validation: the physics and its parameter files live in
//! `plant-sim`, the control laws in `auvms-control`, the scenario files in `auvms-scenario`.

pub mod control;
pub mod messages;
pub mod service;

pub use control::{ControlOp, ControlRequest, ControlResponse, ControlStatus, LawId};
pub use messages::{
    ActuatorCommand, CommandMode, ControlCommand, ExternalReference, Header, HeaderError,
    PlantAnnouncement, PlantState, StateFlags, Telemetry, TickTiming, ALL_FRESH, CHANNELS, JOINTS,
    MAX_THRUSTERS, PROTOCOL_VERSION, SCENARIO_NAME_LEN,
};
pub use service::{ServiceNameError, ServiceNames};
