//! The ports of each role, opened in one call each.
//!
//! | role | publishes | receives | wakes / is woken by |
//! |---|---|---|---|
//! | [`PlantPorts`] | state | command (latest value) | notifies the state event, listens on the command event |
//! | [`ControllerPorts`] | command, telemetry | state (latest value); control requests (answered) | notifies the command event, listens on the state event |
//! | [`ObserverPorts`] | nothing | telemetry, state and command (every sample, or the latest) | nothing: it polls |
//! | [`TelemetryObserver`] | nothing | telemetry (every sample) | nothing: it polls |
//! | [`ReferencePublisher`] | an external reference (latest value) | nothing | nothing: the controller polls it each tick |
//!
//! A controller whose reference comes from outside (`reference_source = "external"`) opens
//! its ports with [`ControllerPorts::open_with_reference`], which adds the reference's
//! latest-value subscriber.
//!
//! A bridge to another host (`auvms-bridge`) plays the absent peer with the port types of
//! [`crate::bridge`], one per direction.
//!
//! Each holds the node its ports live on, declared last so that it is dropped after them.

use iceoryx2::prelude::*;
use ipc_types::{ControlCommand, ExternalReference, PlantState, ServiceNames, Telemetry};

use crate::control::ControlServer;
use crate::services::{
    create_node, latest_value, open_services, port_error, CommandService, StateService,
    TelemetryService, LATEST_VALUE_BUFFER, OBSERVER_BUFFER, TELEMETRY_BUFFER,
};
use crate::{
    publish, receive_latest, IpcError, Listener, Notifier, PublishError, Publisher, ReceiveFailed,
    Subscriber,
};

/// The plant's side: state out, command in.
pub struct PlantPorts {
    state: Publisher<PlantState>,
    state_notifier: Notifier,
    command: Subscriber<ControlCommand>,
    command_listener: Listener,
    command_service: CommandService,
    _node: Node<ipc::Service>,
}

impl PlantPorts {
    /// Opens the deployment `names` as its plant; `node_name` names this process's node.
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
            command_service: s.command,
            _node: node,
        })
    }

    /// Publishes `state` and wakes the controller.
    pub fn publish_state(&self, state: &PlantState) -> Result<(), PublishError> {
        publish(&self.state, state)?;
        // A lost wake-up costs the controller its state wait, not the state: it reads the
        // latest value before every wait.
        let _ = self.state_notifier.notify();
        Ok(())
    }

    /// The newest command, if one came since the last call.
    pub fn latest_command(&self) -> Result<Option<ControlCommand>, ReceiveFailed> {
        receive_latest(&self.command)
    }

    /// The event the controller notifies after each command.
    pub fn command_listener(&self) -> &Listener {
        &self.command_listener
    }

    /// How many command publishers (controllers) are connected now.
    pub fn controllers_connected(&self) -> usize {
        self.command_service.dynamic_config().number_of_publishers()
    }
}

/// The controller's side: state in, command and telemetry out.
pub struct ControllerPorts {
    state: Subscriber<PlantState>,
    state_listener: Listener,
    command: Publisher<ControlCommand>,
    command_notifier: Notifier,
    telemetry: Publisher<Telemetry>,
    control: ControlServer,
    /// The external reference, for a controller that tracks one.
    reference: Option<Subscriber<ExternalReference>>,
    state_service: StateService,
    _node: Node<ipc::Service>,
}

impl ControllerPorts {
    /// Opens the deployment `names` as its controller; `node_name` names this process's node.
    pub fn open(names: &ServiceNames, node_name: &str) -> Result<Self, IpcError> {
        Self::open_ports(names, node_name, false)
    }

    /// [`ControllerPorts::open`], and the external reference's subscriber (it holds the
    /// newest reference only).
    pub fn open_with_reference(names: &ServiceNames, node_name: &str) -> Result<Self, IpcError> {
        Self::open_ports(names, node_name, true)
    }

    fn open_ports(
        names: &ServiceNames,
        node_name: &str,
        with_reference: bool,
    ) -> Result<Self, IpcError> {
        let node = create_node(node_name)?;
        let s = open_services(&node, names)?;
        let reference = if with_reference {
            let name = names.controller_reference();
            let service = latest_value::<ExternalReference>(&node, &name)?;
            Some(
                service
                    .subscriber_builder()
                    .buffer_size(LATEST_VALUE_BUFFER)
                    .create()
                    .map_err(|e| port_error(&name, e))?,
            )
        } else {
            None
        };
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
            control: ControlServer::open(&node, names)?,
            reference,
            state_service: s.state,
            _node: node,
        })
    }

    /// The control service's server: answers operators' requests (`auvms ctl`).
    pub fn control(&self) -> &ControlServer {
        &self.control
    }

    /// The newest state, if one came since the last call.
    pub fn latest_state(&self) -> Result<Option<PlantState>, ReceiveFailed> {
        receive_latest(&self.state)
    }

    /// The event the plant notifies after each state.
    pub fn state_listener(&self) -> &Listener {
        &self.state_listener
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

    /// How many state publishers (plants) are connected now.
    pub fn plants_connected(&self) -> usize {
        self.state_service.dynamic_config().number_of_publishers()
    }

    /// The newest external reference, if one came since the last call (always `None` for
    /// ports opened without it).
    pub fn latest_reference(&self) -> Result<Option<ExternalReference>, ReceiveFailed> {
        match &self.reference {
            Some(subscriber) => receive_latest(subscriber),
            None => Ok(None),
        }
    }
}

/// A reference source's side (`auvms-ros2`): it publishes the setpoint the controller tracks
/// when its `reference_source` is `external`. Latest value: the controller reads the newest
/// each tick, and a late subscriber still finds the last one sent (and judges its age).
pub struct ReferencePublisher {
    reference: Publisher<ExternalReference>,
    _node: Node<ipc::Service>,
}

impl ReferencePublisher {
    /// Opens the deployment `names`' reference service; `node_name` names this process's node.
    pub fn open(names: &ServiceNames, node_name: &str) -> Result<Self, IpcError> {
        let node = create_node(node_name)?;
        let name = names.controller_reference();
        let service = latest_value::<ExternalReference>(&node, &name)?;
        Ok(Self {
            reference: service
                .publisher_builder()
                .create()
                .map_err(|e| port_error(&name, e))?,
            _node: node,
        })
    }

    pub fn publish(&self, reference: &ExternalReference) -> Result<(), PublishError> {
        publish(&self.reference, reference)
    }
}

/// A bystander's side (a recorder, a test, a monitor): every telemetry sample, and the latest
/// state and command the way the peers see them. It publishes nothing and wakes no one.
pub struct ObserverPorts {
    telemetry: Subscriber<Telemetry>,
    state: Subscriber<PlantState>,
    command: Subscriber<ControlCommand>,
    state_service: StateService,
    telemetry_service: TelemetryService,
    _node: Node<ipc::Service>,
}

impl ObserverPorts {
    /// Opens the deployment `names` as an observer; `node_name` names this process's node.
    ///
    /// Telemetry has no history: subscribe before the controller's first tick to see it all.
    pub fn open(names: &ServiceNames, node_name: &str) -> Result<Self, IpcError> {
        let node = create_node(node_name)?;
        let s = open_services(&node, names)?;
        Ok(Self {
            telemetry: telemetry_subscriber(&s.telemetry, names)?,
            state: s
                .state
                .subscriber_builder()
                .buffer_size(OBSERVER_BUFFER)
                .create()
                .map_err(|e| port_error(&names.plant_state(), e))?,
            command: s
                .command
                .subscriber_builder()
                .buffer_size(OBSERVER_BUFFER)
                .create()
                .map_err(|e| port_error(&names.controller_command(), e))?,
            state_service: s.state,
            telemetry_service: s.telemetry,
            _node: node,
        })
    }

    /// Hands every telemetry sample waiting to `take`, oldest first; returns how many.
    pub fn drain_telemetry(&self, take: impl FnMut(&Telemetry)) -> Result<usize, ReceiveFailed> {
        drain(&self.telemetry, take)
    }

    /// Hands every state waiting (up to the last [`OBSERVER_BUFFER`]) to `take`, oldest first.
    pub fn drain_states(&self, take: impl FnMut(&PlantState)) -> Result<usize, ReceiveFailed> {
        drain(&self.state, take)
    }

    /// Hands every command waiting (up to the last [`OBSERVER_BUFFER`]) to `take`, oldest
    /// first.
    pub fn drain_commands(
        &self,
        take: impl FnMut(&ControlCommand),
    ) -> Result<usize, ReceiveFailed> {
        drain(&self.command, take)
    }

    /// The newest state, if one came since the last call (older ones are dropped).
    pub fn latest_state(&self) -> Result<Option<PlantState>, ReceiveFailed> {
        receive_latest(&self.state)
    }

    /// The newest command, if one came since the last call (older ones are dropped).
    pub fn latest_command(&self) -> Result<Option<ControlCommand>, ReceiveFailed> {
        receive_latest(&self.command)
    }

    /// How many state publishers (plants) are connected now.
    pub fn plants_connected(&self) -> usize {
        self.state_service.dynamic_config().number_of_publishers()
    }

    /// How many telemetry publishers (controllers) are connected now.
    pub fn controllers_connected(&self) -> usize {
        self.telemetry_service
            .dynamic_config()
            .number_of_publishers()
    }
}

/// A subscriber that sees every telemetry sample (up to [`TELEMETRY_BUFFER`] unread).
pub(crate) fn telemetry_subscriber(
    service: &TelemetryService,
    names: &ServiceNames,
) -> Result<Subscriber<Telemetry>, IpcError> {
    service
        .subscriber_builder()
        .buffer_size(TELEMETRY_BUFFER)
        .create()
        .map_err(|e| port_error(&names.controller_telemetry(), e))
}

/// A bystander that reads the controller's telemetry only (`auvms-ros2`): unlike
/// [`ObserverPorts`] it takes none of the few observer slots of the state and command services.
pub struct TelemetryObserver {
    telemetry: Subscriber<Telemetry>,
    _node: Node<ipc::Service>,
}

impl TelemetryObserver {
    /// Opens the deployment `names`' telemetry; `node_name` names this process's node.
    pub fn open(names: &ServiceNames, node_name: &str) -> Result<Self, IpcError> {
        let node = create_node(node_name)?;
        let s = open_services(&node, names)?;
        Ok(Self {
            telemetry: telemetry_subscriber(&s.telemetry, names)?,
            _node: node,
        })
    }

    /// Hands every telemetry sample waiting to `take`, oldest first; returns how many.
    pub fn drain_telemetry(&self, take: impl FnMut(&Telemetry)) -> Result<usize, ReceiveFailed> {
        drain(&self.telemetry, take)
    }
}

/// Hands every sample waiting on `subscriber` to `take`, oldest first; returns how many.
pub(crate) fn drain<T>(
    subscriber: &Subscriber<T>,
    mut take: impl FnMut(&T),
) -> Result<usize, ReceiveFailed>
where
    T: std::fmt::Debug + ZeroCopySend + 'static,
{
    let mut count = 0;
    loop {
        match subscriber.receive() {
            Ok(Some(sample)) => {
                take(sample.payload());
                count += 1;
            }
            Ok(None) => return Ok(count),
            Err(_) => return Err(ReceiveFailed),
        }
    }
}
