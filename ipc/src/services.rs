//! The iceoryx2 services of one deployment and their quality of service, written once.
//!
//! Every role opens the services through [`open_services`], so the settings they request
//! are identical by construction (iceoryx2 refuses to open a service whose settings do not
//! cover the requested ones).
//!
//! * `{prefix}/plant/state` and `{prefix}/controller/command`: latest value (history 1, safe
//!   overflow; the peer's subscriber holds one sample, an observer's up to 2 s): the peer always
//!   gets the newest message, a recorder every message, and a slow reader never blocks the
//!   writer.
//! * `{prefix}/controller/telemetry`: a deep subscriber buffer, so a recorder that is scheduled
//!   late loses nothing; still safe overflow, so the controller never waits for a recorder.
//! * one event service per direction to wake the peer; the payload is read from the
//!   publish-subscribe service.
//!
//! A peer built with another protocol version or message layout has another iceoryx2 type
//! name or size, and iceoryx2 refuses to open the service: [`IpcError::Incompatible`] says so.

use iceoryx2::prelude::*;

use iceoryx2::service::builder::event::EventOpenOrCreateError;
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};
use iceoryx2::service::port_factory::{event, publish_subscribe};
use ipc_types::{ControlCommand, PlantState, ServiceNames, Telemetry};

use crate::IpcError;

/// Samples a telemetry subscriber can hold: 4 s at 1 kHz.
pub const TELEMETRY_BUFFER: usize = 4096;
/// Samples a peer's state or command subscriber holds: the latest only.
pub const LATEST_VALUE_BUFFER: usize = 1;
/// Samples an observer's state or command subscriber can hold: 2 s at 1 kHz, so a recorder
/// polling every few milliseconds sees every message. The peers' own subscribers hold one.
pub const OBSERVER_BUFFER: usize = 2048;
/// Subscribers of the state and command services: the peer, and up to three observers
/// (recorders, bridges, tests).
pub const LATEST_VALUE_MAX_SUBSCRIBERS: usize = 4;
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

/// A node for this process. iceoryx2's signal handling is off (the process installs its own
/// SIGTERM flag), and the resources of dead nodes — a peer killed with SIGKILL — are removed.
pub fn create_node(name: &str) -> Result<Node<ipc::Service>, IpcError> {
    // iceoryx2 warns on stdout about the missing config file; errors still show, and
    // IOX2_LOG_LEVEL=Debug shows everything.
    set_log_level_from_env_or(LogLevel::Error);
    let mut builder = NodeBuilder::new().signal_handling_mode(SignalHandlingMode::Disabled);
    if let Ok(node_name) = NodeName::new(name) {
        builder = builder.name(&node_name);
    }
    let node = builder.create::<ipc::Service>().map_err(IpcError::Node)?;
    // Best effort: a node that cannot be cleaned now (another process is at it) is skipped.
    let _ = node.try_cleanup_dead_nodes();
    Ok(node)
}

pub(crate) fn service_name(name: &str) -> Result<ServiceName, IpcError> {
    ServiceName::new(name).map_err(|e| IpcError::Open {
        service: name.to_owned(),
        reason: format!("not a valid service name: {e:?}"),
    })
}

pub(crate) fn pubsub_error<T: ZeroCopySend>(
    service: &str,
    error: PublishSubscribeOpenOrCreateError,
) -> IpcError {
    match error {
        PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
            PublishSubscribeOpenError::IncompatibleTypes,
        ) => IpcError::Incompatible {
            service: service.to_owned(),
            // SAFETY: `type_name` only returns the string the derive attached to `T`; it has
            // no precondition on `T` or on anything the caller holds.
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

pub(crate) fn event_error(service: &str, error: EventOpenOrCreateError) -> IpcError {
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
    let state = latest_value::<PlantState>(node, &names.plant_state())?;
    let command = latest_value::<ControlCommand>(node, &names.controller_command())?;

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

    let state_event = wake_up(node, &names.plant_state_event())?;
    let command_event = wake_up(node, &names.controller_command_event())?;

    Ok(Services {
        state,
        state_event,
        command,
        command_event,
        telemetry,
    })
}

/// A latest-value service: history 1, safe overflow, and subscribers that hold one sample (the
/// peers, [`LATEST_VALUE_BUFFER`]) or up to [`OBSERVER_BUFFER`] (observers that record every
/// message). A peer always gets the newest message, a slow reader never blocks the writer, and
/// a late subscriber still sees the last message sent.
pub fn latest_value<T>(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<publish_subscribe::PortFactory<ipc::Service, T, ()>, IpcError>
where
    T: std::fmt::Debug + ZeroCopySend + 'static,
{
    node.service_builder(&service_name(name)?)
        .publish_subscribe::<T>()
        .history_size(1)
        .subscriber_max_buffer_size(OBSERVER_BUFFER)
        .max_subscribers(LATEST_VALUE_MAX_SUBSCRIBERS)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| pubsub_error::<T>(name, e))
}

/// An event service that wakes the peer; the payload is read from a publish-subscribe service.
pub fn wake_up(node: &Node<ipc::Service>, name: &str) -> Result<EventService, IpcError> {
    node.service_builder(&service_name(name)?)
        .event()
        .open_or_create()
        .map_err(|e| event_error(name, e))
}

/// A port-creation failure on `service`.
pub(crate) fn port_error(service: &str, error: impl std::fmt::Debug) -> IpcError {
    IpcError::Port {
        service: service.to_owned(),
        reason: format!("{error:?}"),
    }
}
