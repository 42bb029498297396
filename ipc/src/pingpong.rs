//! The bare ping-pong pair that `auvms bench` measures the project's round trip against: one
//! side publishes `Out` and listens for `In`, the other the reverse, on four services of a
//! prefix of their own, with the same latest-value QoS and wake-up events as a deployment.

use iceoryx2::prelude::*;

use crate::services::{create_node, latest_value, port_error, wake_up};
use crate::wait::wait_for_event_until;
use crate::{publish, IpcError, Listener, Notifier, PublishError, Publisher, Subscriber};
use auvms_runtime::clock::{monotonic_now_ns, MonotonicClock};

/// The four service names of one pair under `prefix`.
pub struct PairNames {
    pub ping: String,
    pub pong: String,
    pub ping_event: String,
    pub pong_event: String,
}

impl PairNames {
    pub fn new(prefix: &str) -> Self {
        Self {
            ping: format!("{prefix}/ping"),
            pong: format!("{prefix}/pong"),
            ping_event: format!("{prefix}/ping/event"),
            pong_event: format!("{prefix}/pong/event"),
        }
    }
}

/// One side's ports: it publishes `Out`, receives `In`, notifies and listens for wake-ups.
pub struct PairPorts<Out, In>
where
    Out: std::fmt::Debug + ZeroCopySend + 'static,
    In: std::fmt::Debug + ZeroCopySend + 'static,
{
    publisher: Publisher<Out>,
    subscriber: Subscriber<In>,
    notifier: Notifier,
    listener: Listener,
    _node: Node<ipc::Service>,
}

impl<Out, In> PairPorts<Out, In>
where
    Out: Copy + std::fmt::Debug + ZeroCopySend + 'static,
    In: Copy + std::fmt::Debug + ZeroCopySend + 'static,
{
    /// Opens the side that publishes on `out` and notifies `notify`, and receives on `inbound`
    /// woken by `listen`.
    pub fn open(out: &str, inbound: &str, notify: &str, listen: &str) -> Result<Self, IpcError> {
        let node = create_node("auvms-bench-pair")?;
        let out_service = latest_value::<Out>(&node, out)?;
        let in_service = latest_value::<In>(&node, inbound)?;
        let notify_service = wake_up(&node, notify)?;
        let listen_service = wake_up(&node, listen)?;
        Ok(Self {
            publisher: out_service
                .publisher_builder()
                .create()
                .map_err(|e| port_error(out, e))?,
            subscriber: in_service
                .subscriber_builder()
                .create()
                .map_err(|e| port_error(inbound, e))?,
            notifier: notify_service
                .notifier_builder()
                .create()
                .map_err(|e| port_error(notify, e))?,
            listener: listen_service
                .listener_builder()
                .create()
                .map_err(|e| port_error(listen, e))?,
            _node: node,
        })
    }

    /// Sends `message`; wakes the peer unless it busy-polls.
    pub fn send(&self, message: &Out, wake_peer: bool) -> Result<(), PublishError> {
        publish(&self.publisher, message)?;
        if wake_peer {
            let _ = self.notifier.notify();
        }
        Ok(())
    }

    /// The first message received until `deadline_ns` that `accept` takes, spinning on
    /// `receive()` (`busy_poll`) or sleeping in the listener as the daemon does.
    pub fn receive_until(
        &self,
        busy_poll: bool,
        deadline_ns: u64,
        mut accept: impl FnMut(&In) -> bool,
    ) -> Result<Option<In>, crate::ReceiveFailed> {
        loop {
            while let Some(sample) = self
                .subscriber
                .receive()
                .map_err(|_| crate::ReceiveFailed)?
            {
                if accept(sample.payload()) {
                    return Ok(Some(*sample.payload()));
                }
            }
            if monotonic_now_ns() >= deadline_ns {
                return Ok(None);
            }
            if busy_poll {
                std::hint::spin_loop();
            } else {
                // The daemon's wait: ppoll on the listener's descriptor, a high-resolution
                // timeout, then the notifications drained.
                wait_for_event_until(&self.listener, &MonotonicClock::new(), deadline_ns);
            }
        }
    }
}
