//! The one place the AUVMS stack opens iceoryx2 ports.
//!
//! * [`services`]: the five services of a deployment and their quality of service, set once.
//! * [`ports`]: the ports of each role — [`PlantPorts`], [`ControllerPorts`],
//!   [`ObserverPorts`], [`TelemetryObserver`] — each opened in one call, with the node they live
//!   on.
//! * [`publish`] writes a whole message into a loaned sample and sends it (zero-copy, no
//!   serialisation, no allocation, no `unsafe`); [`receive_latest`] keeps latest-value
//!   semantics; [`wait`] blocks for the peer's event to an absolute deadline.
//! * [`control`]: the controller's control service (request-response): [`ControlServer`]
//!   for the daemon, [`ControlClient`] for `auvms ctl`.
//! * [`pingpong`]: the bare ping-pong pair the latency bench measures the project against.
//! * [`bridge`]: the ports of `auvms-bridge`, which stands in for the peer on another host.
//!
//! Ports of `ipc::Service` are not `Send`: open them on the thread that uses them.

pub mod bridge;
pub mod control;
pub mod pingpong;
pub mod ports;
pub mod services;
pub mod wait;

use iceoryx2::node::NodeCreationFailure;
use iceoryx2::prelude::*;

pub use control::{ControlClient, ControlError, ControlServer};
pub use ports::{
    ControllerPorts, ObserverPorts, PlantPorts, ReferencePublisher, TelemetryObserver,
};
pub use services::{create_node, OBSERVER_BUFFER, TELEMETRY_BUFFER, TELEMETRY_MAX_SUBSCRIBERS};
pub use wait::{drain_events, wait_for_event_until, wait_for_notification_until, EventWait};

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

/// Zero-copy publish of a whole message: loans a sample in shared memory, writes `message`
/// into it and sends it. No serialisation, no allocation; the sample is initialised by
/// construction, so nothing a caller passes can send uninitialised memory.
pub fn publish<T>(publisher: &Publisher<T>, message: &T) -> Result<(), PublishError>
where
    T: Copy + std::fmt::Debug + ZeroCopySend + 'static,
{
    let sample = publisher.loan_uninit().map_err(|_| PublishError::Loan)?;
    sample
        .write_payload(*message)
        .send()
        .map(|_| ())
        .map_err(|_| PublishError::Send)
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
