//! What the control loop needs of its ports, and nothing more: the loop is generic over it, so
//! its timing and SAFE logic can be driven by a scripted plant in tests, with no process and no
//! shared memory.

use auvms_ipc::{ControllerPorts, EventWait};
use auvms_runtime::clock::Clock;
use ipc_types::{
    ControlCommand, ControlRequest, ControlResponse, ExternalReference, PlantState, Telemetry,
};

/// The controller's side of the link to the plant.
///
/// Implementations are called on the real-time path: they must not allocate, block beyond the
/// deadline they are given, log or panic. Failures to publish are dropped, as the loop cannot
/// do better than to try again next tick.
pub trait ControllerIo {
    /// The newest state, if one came since the last call (a failed receive counts as none).
    fn latest_state(&self) -> Option<PlantState>;

    /// Blocks until the plant notifies the state event or `clock` reaches `deadline_ns`, without
    /// consuming the notification (see [`auvms_ipc::wait_for_notification_until`]). Never
    /// spins.
    fn wait_for_state_until(&self, clock: &impl Clock, deadline_ns: u64) -> EventWait;

    /// Consumes the pending state notifications without blocking.
    fn drain_state_events(&self);

    /// Publishes `command` and wakes the plant.
    fn publish_command(&self, command: &ControlCommand);

    /// Publishes one telemetry sample.
    fn publish_telemetry(&self, telemetry: &Telemetry);

    /// Answers the control requests waiting (`auvms ctl`) with `answer`, without blocking.
    /// Ports without a control service have nothing to answer.
    fn serve_control(&self, _answer: impl FnMut(&ControlRequest) -> ControlResponse) {}

    /// The newest external reference, if one came since the last call (a failed receive
    /// counts as none). Ports without a reference service have none.
    fn latest_reference(&self) -> Option<ExternalReference> {
        None
    }
}

impl ControllerIo for ControllerPorts {
    fn latest_state(&self) -> Option<PlantState> {
        ControllerPorts::latest_state(self).ok().flatten()
    }

    fn wait_for_state_until(&self, clock: &impl Clock, deadline_ns: u64) -> EventWait {
        auvms_ipc::wait_for_notification_until(self.state_listener(), clock, deadline_ns)
    }

    fn drain_state_events(&self) {
        auvms_ipc::drain_events(self.state_listener());
    }

    fn publish_command(&self, command: &ControlCommand) {
        let _ = ControllerPorts::publish_command(self, command);
    }

    fn publish_telemetry(&self, telemetry: &Telemetry) {
        let _ = ControllerPorts::publish_telemetry(self, telemetry);
    }

    fn serve_control(&self, answer: impl FnMut(&ControlRequest) -> ControlResponse) {
        self.control().serve(answer);
    }

    fn latest_reference(&self) -> Option<ExternalReference> {
        ControllerPorts::latest_reference(self).ok().flatten()
    }
}
