//! The ports of a bridge that carries a deployment to another host (`auvms-bridge`).
//!
//! A bridge stands in for the process that lives on the other host: on the plant's host it is
//! the controller, on the controller's host it is the plant. It moves messages in two
//! directions, each on a thread of its own (ports are not `Send`), so each direction has its own
//! port type here, opened on its own node:
//!
//! | host | type | receives from iceoryx2 | publishes on iceoryx2 |
//! |---|---|---|---|
//! | plant's | [`PlantHostReader`] | state (latest value, woken by the state event) | |
//! | plant's | [`PlantHostWriter`] | | command (and wakes the plant), telemetry |
//! | controller's | [`ControllerHostReader`] | command (latest value, woken by the command event), telemetry (every sample) | |
//! | controller's | [`ControllerHostWriter`] | | state (and wakes the controller) |
//!
//! Every service is opened through [`open_services`], so a bridge asks for exactly the QoS the
//! plant and the controller ask for, and a peer of another protocol version is refused the
//! same way.

use iceoryx2::prelude::*;
use ipc_types::{ControlCommand, PlantState, ServiceNames, Telemetry};

use crate::services::{create_node, open_services, port_error, LATEST_VALUE_BUFFER};
use crate::{
    publish, receive_latest, IpcError, Listener, Notifier, PublishError, Publisher, ReceiveFailed,
    Subscriber,
};

/// On the plant's host: the states the plant publishes, as the controller would read them.
pub struct PlantHostReader {
    state: Subscriber<PlantState>,
    state_listener: Listener,
    _node: Node<ipc::Service>,
}

impl PlantHostReader {
    pub fn open(names: &ServiceNames, node_name: &str) -> Result<Self, IpcError> {
        let node = create_node(node_name)?;
        let s = open_services(&node, names)?;
        Ok(Self {
            state: s
                .state
                .subscriber_builder()
                .buffer_size(LATEST_VALUE_BUFFER)
                .create()
                .map_err(|e| port_error(&names.plant_state(), e))?,
            state_listener: s
                .state_event
                .listener_builder()
                .create()
                .map_err(|e| port_error(&names.plant_state_event(), e))?,
            _node: node,
        })
    }

    /// The newest state, if one came since the last call.
    pub fn latest_state(&self) -> Result<Option<PlantState>, ReceiveFailed> {
        receive_latest(&self.state)
    }

    /// The event the plant notifies after each state.
    pub fn state_listener(&self) -> &Listener {
        &self.state_listener
    }
}

/// On the plant's host: the controller's commands and telemetry, as the controller would
/// publish them.
pub struct PlantHostWriter {
    command: Publisher<ControlCommand>,
    command_notifier: Notifier,
    telemetry: Publisher<Telemetry>,
    _node: Node<ipc::Service>,
}

impl PlantHostWriter {
    pub fn open(names: &ServiceNames, node_name: &str) -> Result<Self, IpcError> {
        let node = create_node(node_name)?;
        let s = open_services(&node, names)?;
        Ok(Self {
            command: s
                .command
                .publisher_builder()
                .create()
                .map_err(|e| port_error(&names.controller_command(), e))?,
            command_notifier: s
                .command_event
                .notifier_builder()
                .create()
                .map_err(|e| port_error(&names.controller_command_event(), e))?,
            telemetry: s
                .telemetry
                .publisher_builder()
                .create()
                .map_err(|e| port_error(&names.controller_telemetry(), e))?,
            _node: node,
        })
    }

    /// Publishes `command` and wakes the plant.
    pub fn publish_command(&self, command: &ControlCommand) -> Result<(), PublishError> {
        publish(&self.command, command)?;
        let _ = self.command_notifier.notify();
        Ok(())
    }

    /// Publishes one telemetry sample; recorders poll, so nobody is woken.
    pub fn publish_telemetry(&self, telemetry: &Telemetry) -> Result<(), PublishError> {
        publish(&self.telemetry, telemetry)
    }
}

/// On the controller's host: the commands and telemetry the controller publishes.
pub struct ControllerHostReader {
    command: Subscriber<ControlCommand>,
    command_listener: Listener,
    telemetry: Subscriber<Telemetry>,
    _node: Node<ipc::Service>,
}

impl ControllerHostReader {
    pub fn open(names: &ServiceNames, node_name: &str) -> Result<Self, IpcError> {
        let node = create_node(node_name)?;
        let s = open_services(&node, names)?;
        Ok(Self {
            command: s
                .command
                .subscriber_builder()
                .buffer_size(LATEST_VALUE_BUFFER)
                .create()
                .map_err(|e| port_error(&names.controller_command(), e))?,
            command_listener: s
                .command_event
                .listener_builder()
                .create()
                .map_err(|e| port_error(&names.controller_command_event(), e))?,
            telemetry: crate::ports::telemetry_subscriber(&s.telemetry, names)?,
            _node: node,
        })
    }

    /// The newest command, if one came since the last call.
    pub fn latest_command(&self) -> Result<Option<ControlCommand>, ReceiveFailed> {
        receive_latest(&self.command)
    }

    /// The event the controller notifies after each command.
    pub fn command_listener(&self) -> &Listener {
        &self.command_listener
    }

    /// Hands every telemetry sample waiting to `take`, oldest first; returns how many.
    pub fn drain_telemetry(&self, take: impl FnMut(&Telemetry)) -> Result<usize, ReceiveFailed> {
        crate::ports::drain(&self.telemetry, take)
    }
}

/// On the controller's host: the plant's states, as the plant would publish them.
pub struct ControllerHostWriter {
    state: Publisher<PlantState>,
    state_notifier: Notifier,
    _node: Node<ipc::Service>,
}

impl ControllerHostWriter {
    pub fn open(names: &ServiceNames, node_name: &str) -> Result<Self, IpcError> {
        let node = create_node(node_name)?;
        let s = open_services(&node, names)?;
        Ok(Self {
            state: s
                .state
                .publisher_builder()
                .create()
                .map_err(|e| port_error(&names.plant_state(), e))?,
            state_notifier: s
                .state_event
                .notifier_builder()
                .create()
                .map_err(|e| port_error(&names.plant_state_event(), e))?,
            _node: node,
        })
    }

    /// Publishes `state` and wakes the controller.
    pub fn publish_state(&self, state: &PlantState) -> Result<(), PublishError> {
        publish(&self.state, state)?;
        let _ = self.state_notifier.notify();
        Ok(())
    }
}
