//! The controller's control service, `{prefix}/controller/control` (iceoryx2
//! request-response): the daemon answers with a [`ControlServer`] it polls once per tick,
//! `auvms ctl` asks with a [`ControlClient`].
//!
//! Quality of service, written once ([`open_control_service`]): one server (the controller),
//! up to [`CONTROL_MAX_CLIENTS`] clients with one request in flight each, a response buffer of
//! one. The server never blocks: [`ControlServer::serve`] answers what is waiting, at most
//! [`CONTROL_MAX_PER_POLL`] requests a call, and returns.

use std::time::{Duration, Instant};

use iceoryx2::prelude::*;
use iceoryx2::service::builder::request_response::{
    RequestResponseOpenError, RequestResponseOpenOrCreateError,
};
use iceoryx2::service::port_factory::request_response;
use ipc_types::{ControlRequest, ControlResponse, ServiceNames};

use crate::services::{create_node, port_error, service_name};
use crate::IpcError;

/// Clients (operators' `auvms ctl` processes) connected at once.
pub const CONTROL_MAX_CLIENTS: usize = 4;
/// Requests answered per [`ControlServer::serve`] call, so a flood of requests cannot stretch
/// a tick.
pub const CONTROL_MAX_PER_POLL: usize = 2;

pub type ControlService =
    request_response::PortFactory<ipc::Service, ControlRequest, (), ControlResponse, ()>;
type Server = iceoryx2::port::server::Server<ipc::Service, ControlRequest, (), ControlResponse, ()>;
type Client = iceoryx2::port::client::Client<ipc::Service, ControlRequest, (), ControlResponse, ()>;

fn incompatible<T: ZeroCopySend>(service: &str) -> IpcError {
    IpcError::Incompatible {
        service: service.to_owned(),
        // SAFETY: `type_name` only returns the string the derive attached to `T`; it has no
        // precondition on `T` or on anything the caller holds.
        type_name: unsafe { <T as ZeroCopySend>::type_name() },
        size: size_of::<T>(),
        version: ipc_types::PROTOCOL_VERSION,
    }
}

fn open_error(service: &str, error: RequestResponseOpenError) -> IpcError {
    match error {
        RequestResponseOpenError::IncompatibleRequestOrResponseType => {
            incompatible::<ControlRequest>(service)
        }
        other => IpcError::Open {
            service: service.to_owned(),
            reason: format!("{other:?}"),
        },
    }
}

/// Opens the control service of `names`, creating it unless `create` is false (a client must
/// not create the service of a controller that is not there).
fn open_control_service(
    node: &Node<ipc::Service>,
    names: &ServiceNames,
    create: bool,
) -> Result<Option<ControlService>, IpcError> {
    let name = names.controller_control();
    let builder = node
        .service_builder(&service_name(&name)?)
        .request_response::<ControlRequest, ControlResponse>()
        .max_servers(1)
        .max_clients(CONTROL_MAX_CLIENTS)
        .max_active_requests_per_client(1)
        .max_response_buffer_size(1);
    if create {
        builder.open_or_create().map(Some).map_err(|e| match e {
            RequestResponseOpenOrCreateError::RequestResponseOpenError(e) => open_error(&name, e),
            other => IpcError::Open {
                service: name.clone(),
                reason: format!("{other:?}"),
            },
        })
    } else {
        match builder.open() {
            Ok(service) => Ok(Some(service)),
            Err(RequestResponseOpenError::DoesNotExist) => Ok(None),
            Err(e) => Err(open_error(&name, e)),
        }
    }
}

/// The controller's side of the control service.
pub struct ControlServer {
    server: Server,
    _service: ControlService,
}

impl ControlServer {
    /// Opens (or creates) the control service of `names` on `node` and its server port.
    pub(crate) fn open(node: &Node<ipc::Service>, names: &ServiceNames) -> Result<Self, IpcError> {
        let name = names.controller_control();
        let service = open_control_service(node, names, true)?.ok_or_else(|| IpcError::Open {
            service: name.clone(),
            reason: "the service vanished while it was being created".into(),
        })?;
        let server = service
            .server_builder()
            .create()
            .map_err(|e| port_error(&name, e))?;
        Ok(Self {
            server,
            _service: service,
        })
    }

    /// Answers the requests waiting (at most [`CONTROL_MAX_PER_POLL`]) with `answer`, without
    /// blocking; returns how many. A response that cannot be sent (the client went away) is
    /// dropped.
    pub fn serve(&self, mut answer: impl FnMut(&ControlRequest) -> ControlResponse) -> usize {
        let mut served = 0;
        while served < CONTROL_MAX_PER_POLL {
            match self.server.receive() {
                Ok(Some(request)) => {
                    let response = answer(request.payload());
                    let _ = request.send_copy(response);
                    served += 1;
                }
                Ok(None) | Err(_) => break,
            }
        }
        served
    }
}

/// Why a control request got no answer.
#[derive(Debug, thiserror::Error)]
pub enum ControlError {
    #[error("no controller is serving on prefix {prefix:?} (no control service)")]
    NoController { prefix: String },
    #[error("no answer from the controller on prefix {prefix:?} within {timeout_ms} ms")]
    Timeout { prefix: String, timeout_ms: u128 },
    #[error("sending the request to {service:?} failed: {reason}")]
    Send { service: String, reason: String },
    #[error("receiving the answer from {service:?} failed: {reason}")]
    Receive { service: String, reason: String },
    #[error(transparent)]
    Ipc(#[from] IpcError),
}

/// An operator's side of the control service (`auvms ctl`): one request at a time.
pub struct ControlClient {
    client: Client,
    service: ControlService,
    names: ServiceNames,
    _node: Node<iceoryx2::service::ipc::Service>,
}

impl ControlClient {
    /// Opens the control service of `names` as a client; [`ControlError::NoController`] when
    /// no controller has created it or none serves it now.
    pub fn open(names: &ServiceNames, node_name: &str) -> Result<Self, ControlError> {
        let node = create_node(node_name)?;
        let no_controller = || ControlError::NoController {
            prefix: names.prefix().to_owned(),
        };
        let service = open_control_service(&node, names, false)?.ok_or_else(no_controller)?;
        if service.dynamic_config().number_of_servers() == 0 {
            return Err(no_controller());
        }
        let client = service
            .client_builder()
            .create()
            .map_err(|e| port_error(&names.controller_control(), e))?;
        Ok(Self {
            client,
            service,
            names: names.clone(),
            _node: node,
        })
    }

    /// Sends `request` and waits up to `timeout` for the answer, polling every millisecond.
    pub fn request(
        &self,
        request: &ControlRequest,
        timeout: Duration,
    ) -> Result<ControlResponse, ControlError> {
        let service = self.names.controller_control();
        let pending = self
            .client
            .send_copy(*request)
            .map_err(|e| ControlError::Send {
                service: service.clone(),
                reason: format!("{e:?}"),
            })?;
        let start = Instant::now();
        loop {
            match pending.receive() {
                Ok(Some(response)) => return Ok(*response.payload()),
                Ok(None) => {}
                Err(e) => {
                    return Err(ControlError::Receive {
                        service,
                        reason: format!("{e:?}"),
                    })
                }
            }
            if start.elapsed() >= timeout {
                let prefix = self.names.prefix().to_owned();
                return Err(if self.service.dynamic_config().number_of_servers() == 0 {
                    ControlError::NoController { prefix }
                } else {
                    ControlError::Timeout {
                        prefix,
                        timeout_ms: timeout.as_millis(),
                    }
                });
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}
