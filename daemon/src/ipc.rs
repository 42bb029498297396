//! The controller's iceoryx2 ports: state in, command and telemetry out, and the two events.
//!
//! Created on the loop's thread (ports of `ipc::Service` are not `Send`). The service
//! definitions are shared with the plant ([`auvms_ipc`]).

use auvms_ipc::{IpcError, Listener, Notifier, Publisher, Subscriber};
use iceoryx2::prelude::{ipc, Node};
use ipc_types::{ControlCommand, PlantState, ServiceNames, Telemetry};

pub struct ControllerPorts {
    pub state: Subscriber<PlantState>,
    pub state_listener: Listener,
    pub command: Publisher<ControlCommand>,
    pub command_notifier: Notifier,
    pub telemetry: Publisher<Telemetry>,
}

impl ControllerPorts {
    /// Opens the services of `names` and creates the ports; the node must outlive them.
    pub fn open(names: &ServiceNames) -> Result<(Node<ipc::Service>, Self), IpcError> {
        let node = auvms_ipc::create_node("auvms-controller")?;
        let s = auvms_ipc::open_services(&node, names)?;
        let ports = Self {
            state: s
                .state
                .subscriber_builder()
                .create()
                .map_err(|e| auvms_ipc::port_error(&names.plant_state(), e))?,
            state_listener: s
                .state_event
                .listener_builder()
                .create()
                .map_err(|e| auvms_ipc::port_error(&names.plant_state_event(), e))?,
            command: s
                .command
                .publisher_builder()
                .create()
                .map_err(|e| auvms_ipc::port_error(&names.controller_command(), e))?,
            command_notifier: s
                .command_event
                .notifier_builder()
                .create()
                .map_err(|e| auvms_ipc::port_error(&names.controller_command_event(), e))?,
            telemetry: s
                .telemetry
                .publisher_builder()
                .create()
                .map_err(|e| auvms_ipc::port_error(&names.controller_telemetry(), e))?,
        };
        Ok((node, ports))
    }
}
