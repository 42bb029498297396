//! The iceoryx2 services of one deployment and their quality of service.
//!
//! Both processes open the services through [`open_services`], so the settings they request
//! are identical by construction (iceoryx2 refuses to open a service whose settings do not
//! cover the requested ones). The definitions live in the plant crate because it is the lower
//! of the two crates: the controller daemon depends on it, not the other way round.
//!
//! * `{prefix}/plant/state` and `{prefix}/controller/command`: latest value only (history 1,
//!   subscriber buffer 1, safe overflow): a reader always gets the newest message and a slow
//!   reader never blocks the writer.
//! * `{prefix}/controller/telemetry`: a deep subscriber buffer, so a recorder that is scheduled
//!   late loses nothing; still safe overflow, so the controller never waits for a recorder.
//! * one event service per direction to wake the peer; the payload is read from the
//!   publish-subscribe service.
//!
//! A peer built with another protocol version or message layout has another iceoryx2 type
//! name or size, and iceoryx2 refuses to open the service: [`IpcError::Incompatible`] says so.

use iceoryx2::node::NodeCreationFailure;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::EventOpenOrCreateError;
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};
use iceoryx2::service::port_factory::{event, publish_subscribe};
use ipc_types::{ControlCommand, PlantState, ServiceNames, Telemetry};

/// Samples a telemetry subscriber can hold: 4 s at 1 kHz.
pub const TELEMETRY_BUFFER: usize = 4096;
/// Telemetry subscribers (recorders) per deployment.
pub const TELEMETRY_MAX_SUBSCRIBERS: usize = 4;

pub type StateService = publish_subscribe::PortFactory<ipc::Service, PlantState, ()>;
pub type CommandService = publish_subscribe::PortFactory<ipc::Service, ControlCommand, ()>;
pub type TelemetryService = publish_subscribe::PortFactory<ipc::Service, Telemetry, ()>;
pub type EventService = event::PortFactory<ipc::Service>;

/// The port factories of one deployment. Ports made from them belong to the thread that makes
/// them (`ipc::Service` ports are not `Send`).
pub struct Services {
    pub state: StateService,
    pub state_event: EventService,
    pub command: CommandService,
    pub command_event: EventService,
    pub telemetry: TelemetryService,
}

/// Why the services could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    #[error("service prefix: {0}")]
    Prefix(#[from] ipc_types::ServiceNameError),
    #[error("cannot create the iceoryx2 node: {0:?} (set IOX2_LOG_LEVEL=Debug for the cause)")]
    Node(NodeCreationFailure),
    #[error(
        "service {service:?} was created by a peer with a different protocol version or \
         message layout: it does not carry {type_name} of {size} bytes (protocol version {version} \
         of this build); refusing to talk to it"
    )]
    Incompatible {
        service: String,
        type_name: &'static str,
        size: usize,
        version: u32,
    },
    #[error("cannot open service {service:?}: {reason} (set IOX2_LOG_LEVEL=Debug for the cause)")]
    Open { service: String, reason: String },
    #[error("cannot create a port on {service:?}: {reason}")]
    Port { service: String, reason: String },
}

/// A node for this process. iceoryx2's signal handling is off (the process installs its own
/// SIGTERM flag), and the resources of dead nodes — a peer killed with SIGKILL — are removed.
pub fn create_node(name: &str) -> Result<Node<ipc::Service>, IpcError> {
    let mut builder = NodeBuilder::new().signal_handling_mode(SignalHandlingMode::Disabled);
    if let Ok(node_name) = NodeName::new(name) {
        builder = builder.name(&node_name);
    }
    let node = builder.create::<ipc::Service>().map_err(IpcError::Node)?;
    // Best effort: a node that cannot be cleaned now (another process is at it) is skipped.
    let _ = node.try_cleanup_dead_nodes();
    Ok(node)
}

fn service_name(name: &str) -> Result<ServiceName, IpcError> {
    ServiceName::new(name).map_err(|e| IpcError::Open {
        service: name.to_owned(),
        reason: format!("not a valid service name: {e:?}"),
    })
}

fn pubsub_error<T: ZeroCopySend>(
    service: &str,
    error: PublishSubscribeOpenOrCreateError,
) -> IpcError {
    match error {
        PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
            PublishSubscribeOpenError::IncompatibleTypes,
        ) => IpcError::Incompatible {
            service: service.to_owned(),
            // SAFETY: reads the type name the derive macro attached; no layout is assumed.
            type_name: unsafe { <T as ZeroCopySend>::type_name() },
            size: size_of::<T>(),
            version: ipc_types::PROTOCOL_VERSION,
        },
        other => IpcError::Open {
            service: service.to_owned(),
            reason: format!("{other:?}"),
        },
    }
}

fn event_error(service: &str, error: EventOpenOrCreateError) -> IpcError {
    IpcError::Open {
        service: service.to_owned(),
        reason: format!("{error:?}"),
    }
}

/// Opens (or creates) the five services of the deployment `names`.
pub fn open_services(
    node: &Node<ipc::Service>,
    names: &ServiceNames,
) -> Result<Services, IpcError> {
    let state_name = names.plant_state();
    let state = node
        .service_builder(&service_name(&state_name)?)
        .publish_subscribe::<PlantState>()
        .history_size(1)
        .subscriber_max_buffer_size(1)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| pubsub_error::<PlantState>(&state_name, e))?;

    let command_name = names.controller_command();
    let command = node
        .service_builder(&service_name(&command_name)?)
        .publish_subscribe::<ControlCommand>()
        .history_size(1)
        .subscriber_max_buffer_size(1)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| pubsub_error::<ControlCommand>(&command_name, e))?;

    let telemetry_name = names.controller_telemetry();
    let telemetry = node
        .service_builder(&service_name(&telemetry_name)?)
        .publish_subscribe::<Telemetry>()
        .history_size(0)
        .subscriber_max_buffer_size(TELEMETRY_BUFFER)
        .max_subscribers(TELEMETRY_MAX_SUBSCRIBERS)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| pubsub_error::<Telemetry>(&telemetry_name, e))?;

    let state_event_name = names.plant_state_event();
    let state_event = node
        .service_builder(&service_name(&state_event_name)?)
        .event()
        .open_or_create()
        .map_err(|e| event_error(&state_event_name, e))?;

    let command_event_name = names.controller_command_event();
    let command_event = node
        .service_builder(&service_name(&command_event_name)?)
        .event()
        .open_or_create()
        .map_err(|e| event_error(&command_event_name, e))?;

    Ok(Services {
        state,
        state_event,
        command,
        command_event,
        telemetry,
    })
}

/// A port-creation failure on `service`.
pub fn port_error(service: &str, error: impl std::fmt::Debug) -> IpcError {
    IpcError::Port {
        service: service.to_owned(),
        reason: format!("{error:?}"),
    }
}
