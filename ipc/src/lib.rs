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

pub type Publisher<T> = iceoryx2::port::publisher::Publisher<ipc::Service, T, ()>;
pub type Subscriber<T> = iceoryx2::port::subscriber::Subscriber<ipc::Service, T, ()>;
pub type Listener = iceoryx2::port::listener::Listener<ipc::Service>;
pub type Notifier = iceoryx2::port::notifier::Notifier<ipc::Service>;

/// A publish that did not happen; counted by the loops, never logged on the hot path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum PublishError {
    #[error("no shared-memory sample to loan")]
    Loan,
    #[error("sending the sample failed")]
    Send,
}

/// Zero-copy publish: loans a sample in shared memory, lets `fill` write the message into it
/// in place, and sends it. No serialisation, no allocation.
pub fn publish_with<T>(
    publisher: &Publisher<T>,
    fill: impl FnOnce(&mut std::mem::MaybeUninit<T>),
) -> Result<(), PublishError>
where
    T: std::fmt::Debug + ZeroCopySend + 'static,
{
    let mut sample = publisher.loan_uninit().map_err(|_| PublishError::Loan)?;
    fill(sample.payload_mut());
    // SAFETY: every `fill` passed in this crate and the daemon writes the whole message with
    // `MaybeUninit::write`.
    let sample = unsafe { sample.assume_init() };
    sample.send().map(|_| ()).map_err(|_| PublishError::Send)
}

/// The newest message waiting on `subscriber`, older ones dropped (latest-value semantics; with
/// a buffer of 1 there is at most one).
pub fn receive_latest<T>(subscriber: &Subscriber<T>) -> Result<Option<T>, ReceiveFailed>
where
    T: Copy + std::fmt::Debug + ZeroCopySend + 'static,
{
    let mut latest = None;
    loop {
        match subscriber.receive() {
            Ok(Some(sample)) => latest = Some(*sample.payload()),
            Ok(None) => return Ok(latest),
            Err(_) => return Err(ReceiveFailed),
        }
    }
}

/// A failed receive (a broken connection); counted, not logged on the hot path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("receiving from the subscriber failed")]
pub struct ReceiveFailed;

/// How a wait for the peer's event ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventWait {
    /// The peer notified (consumed by [`wait_for_event_until`], left pending by
    /// [`wait_for_notification_until`]).
    Notified,
    /// `deadline_ns` passed without a notification.
    DeadlineReached,
    /// A signal interrupted the wait (the caller re-checks its stop flag).
    Interrupted,
}

/// Blocks until the peer notifies `listener` or `CLOCK_MONOTONIC` reaches `deadline_ns`,
/// whichever is first. Never spins.
///
/// iceoryx2's own timed waits are too coarse to bound a 1 ms tick on this kernel:
/// `Listener::timed_wait` rests on `SO_RCVTIMEO` (jiffies; 4 ms at `CONFIG_HZ=250`) and the
/// WaitSet on `epoll_wait` (whole milliseconds, and it allocates per wait). So this polls the
/// listener's file descriptor with `ppoll`, whose timeout is a high-resolution timer, and then
/// consumes the notifications with `try_wait`.
pub fn wait_for_event_until(
    listener: &Listener,
    clock: &impl auvms_runtime::clock::Clock,
    deadline_ns: u64,
) -> EventWait {
    let woke = wait_for_notification_until(listener, clock, deadline_ns);
    if woke == EventWait::Notified {
        drain_events(listener);
    }
    woke
}

/// [`wait_for_event_until`] without consuming the notification it wakes for, so that the
/// caller can read the message first and consume the notifications after, off the path from
/// the peer's publish to the answer. The caller must [`drain_events`] before it waits again
/// (a pending notification makes the wait return at once), and must read once more after
/// draining before it waits: a message landing between its read and the drain leaves no
/// notification behind.
pub fn wait_for_notification_until(
    listener: &Listener,
    clock: &impl auvms_runtime::clock::Clock,
    deadline_ns: u64,
) -> EventWait {
    // SAFETY: the descriptor stays open for the listener's lifetime, which outlives this call.
    let fd = unsafe { listener.file_descriptor().native_handle() };
    loop {
        let now = clock.now_ns();
        if now >= deadline_ns {
            return EventWait::DeadlineReached;
        }
        let remaining = deadline_ns - now;
        let timeout = libc::timespec {
            tv_sec: (remaining / auvms_runtime::clock::NS_PER_S) as libc::time_t,
            tv_nsec: (remaining % auvms_runtime::clock::NS_PER_S) as libc::c_long,
        };
        let mut poll_fd = libc::pollfd {
            fd,
            events: libc::POLLIN,
            revents: 0,
        };
        // SAFETY: one valid pollfd, a valid timespec, no signal mask change.
        let rc = unsafe { libc::ppoll(&mut poll_fd, 1, &timeout, std::ptr::null()) };
        match rc {
            0 => continue,
            n if n > 0 && poll_fd.revents & libc::POLLIN != 0 => return EventWait::Notified,
            n if n > 0 => {
                // POLLERR, POLLHUP or POLLNVAL without data: ppoll would report it again at
                // once, so sleep out the deadline instead of spinning on it.
                clock.sleep_until_ns(deadline_ns);
                return EventWait::DeadlineReached;
            }
            _ => {
                if std::io::Error::last_os_error().raw_os_error() == Some(libc::EINTR) {
                    return EventWait::Interrupted;
                }
                // A broken descriptor: sleep out the deadline instead of spinning on the error.
                clock.sleep_until_ns(deadline_ns);
                return EventWait::DeadlineReached;
            }
        }
    }
}

/// Consumes pending notifications without blocking.
pub fn drain_events(listener: &Listener) {
    let _ = listener.try_wait(|_| {});
}
