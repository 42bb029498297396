//! The two threads of a bridge, one per direction, each with its own iceoryx2 ports (they are
//! not `Send`) opened on the thread that uses them:
//!
//! ```text
//! uplink   (iceoryx2 -> link): read the newest message, woken by the peer's event (never
//!          spinning); encode; put on the link
//! downlink (link -> iceoryx2): block on the link's ring for the newest message; decode and
//!          check; re-stamp; publish and wake the peer
//! ```
//!
//! | side | uplink | downlink |
//! |---|---|---|
//! | plant | state | command, then the telemetry waiting |
//! | controller | command, then the telemetry waiting | state |
//!
//! Nothing is queued on the way: iceoryx2's latest-value services and the link's rings of one
//! keep the newest state and command only. Each thread looks at the stop flag at least every
//! [`IDLE_POLL_NS`].

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

use auvms_ipc::bridge::{
    ControllerHostReader, ControllerHostWriter, PlantHostReader, PlantHostWriter,
};
use auvms_ipc::{drain_events, wait_for_notification_until};
use auvms_runtime::clock::{monotonic_now_ns, Clock, MonotonicClock};
use ipc_types::{ControlCommand, PlantState, ServiceNames, Telemetry};
use zenoh::handlers::RingChannelHandler;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::sample::Sample;
use zenoh::Wait;

use crate::counters::{Counters, SeqTracker, StreamCounters};
use crate::link::{self, Keys, TELEMETRY_RING};
use crate::wire::{self, WireMessage};
use crate::{BridgeError, Side};

/// Longest a relay thread waits before it looks at the stop flag again, ns.
pub const IDLE_POLL_NS: u64 = 100_000_000;
/// How often the controller's host looks for a tick's telemetry after its command, ns.
pub const TELEMETRY_FOLLOW_NS: u64 = 100_000;
/// How long after a command it keeps looking, ns.
pub const TELEMETRY_FOLLOW_LIMIT_NS: u64 = 20_000_000;

type RingSubscriber = Subscriber<RingChannelHandler<Sample>>;

/// This side's Zenoh publishers and subscribers.
pub enum Streams {
    Plant {
        state: Publisher<'static>,
        command: RingSubscriber,
        telemetry: RingSubscriber,
    },
    Controller {
        state: RingSubscriber,
        command: Publisher<'static>,
        telemetry: Publisher<'static>,
    },
}

impl Streams {
    pub fn declare(session: &zenoh::Session, keys: &Keys, side: Side) -> Result<Self, BridgeError> {
        Ok(match side {
            Side::Plant => Self::Plant {
                state: link::publisher(session, &keys.state, true)?,
                command: link::subscriber(session, &keys.command, 1)?,
                telemetry: link::subscriber(session, &keys.telemetry, TELEMETRY_RING)?,
            },
            Side::Controller => Self::Controller {
                state: link::subscriber(session, &keys.state, 1)?,
                command: link::publisher(session, &keys.command, true)?,
                telemetry: link::publisher(session, &keys.telemetry, false)?,
            },
        })
    }
}

/// What both threads share.
pub struct Relay<'a> {
    pub names: &'a ServiceNames,
    pub streams: &'a Streams,
    pub counters: &'a Counters,
    /// The plant's stamps of the states sent (plant side only).
    pub state_times: &'a StateTimes,
    /// Set to stop both threads.
    pub halt: &'a AtomicBool,
}

impl Relay<'_> {
    fn halted(&self) -> bool {
        self.halt.load(Ordering::Relaxed)
    }
}

/// The iceoryx2-to-link direction of this side.
pub fn uplink(relay: &Relay) -> Result<(), BridgeError> {
    let result = match relay.streams {
        Streams::Plant { state, .. } => states_out(relay, state),
        Streams::Controller {
            command, telemetry, ..
        } => commands_out(relay, command, telemetry),
    };
    relay.halt.store(true, Ordering::Relaxed);
    result
}

/// The link-to-iceoryx2 direction of this side.
pub fn downlink(relay: &Relay) -> Result<(), BridgeError> {
    let result = match relay.streams {
        Streams::Plant {
            command, telemetry, ..
        } => commands_in(relay, command, telemetry),
        Streams::Controller { state, .. } => states_in(relay, state),
    };
    relay.halt.store(true, Ordering::Relaxed);
    result
}

/// The plant's host: states from the plant to the link.
fn states_out(relay: &Relay, publisher: &Publisher<'static>) -> Result<(), BridgeError> {
    let reader = PlantHostReader::open(relay.names, "auvms-bridge-state")?;
    let clock = MonotonicClock::new();
    let mut buffer = Vec::with_capacity(size_of::<PlantState>());
    let counters = &relay.counters.state;
    let relay_newest = |buffer: &mut Vec<u8>| {
        if let Ok(Some(state)) = reader.latest_state() {
            relay.state_times.remember(&state);
            send(&state, buffer, publisher, counters);
        }
    };
    // Read, consume the wake-ups, read again, then wait: a state landing between the first
    // read and the drain leaves no wake-up behind but is found by the second read.
    while !relay.halted() {
        relay_newest(&mut buffer);
        drain_events(reader.state_listener());
        relay_newest(&mut buffer);
        let deadline = clock.now_ns() + IDLE_POLL_NS;
        wait_for_notification_until(reader.state_listener(), &clock, deadline);
    }
    Ok(())
}

/// The controller's host: commands (and the telemetry that follows each) to the link.
///
/// Telemetry has no wake-up event (recorders poll), and the controller publishes a tick's
/// telemetry right after its command. So after a command the thread looks again every
/// [`TELEMETRY_FOLLOW_NS`] until that tick's telemetry is sent (for at most
/// [`TELEMETRY_FOLLOW_LIMIT_NS`]), instead of leaving it to the next command: the last tick of
/// a run has no next command, and a controller that exits takes its unread samples with it.
fn commands_out(
    relay: &Relay,
    command_publisher: &Publisher<'static>,
    telemetry_publisher: &Publisher<'static>,
) -> Result<(), BridgeError> {
    let reader = ControllerHostReader::open(relay.names, "auvms-bridge-command")?;
    let clock = MonotonicClock::new();
    let mut buffer = Vec::with_capacity(size_of::<Telemetry>());
    let counters = relay.counters;
    // The tick (command seq) whose telemetry is awaited, and since when.
    let mut awaited: Option<(u64, u64)> = None;
    let mut relay_newest = |buffer: &mut Vec<u8>| {
        if let Ok(Some(command)) = reader.latest_command() {
            send(&command, buffer, command_publisher, &counters.command);
            awaited = Some((command.header.seq, clock.now_ns()));
        }
        let _ = reader.drain_telemetry(|telemetry| {
            send(telemetry, buffer, telemetry_publisher, &counters.telemetry);
            if awaited.is_some_and(|(tick, _)| telemetry.header.seq >= tick) {
                awaited = None;
            }
        });
        let now = clock.now_ns();
        match awaited {
            Some((_, since)) if now.saturating_sub(since) < TELEMETRY_FOLLOW_LIMIT_NS => {
                now + TELEMETRY_FOLLOW_NS
            }
            _ => {
                awaited = None;
                now + IDLE_POLL_NS
            }
        }
    };
    while !relay.halted() {
        relay_newest(&mut buffer);
        drain_events(reader.command_listener());
        let deadline = relay_newest(&mut buffer);
        wait_for_notification_until(reader.command_listener(), &clock, deadline);
    }
    Ok(())
}

/// The controller's host: states from the link to the controller.
fn states_in(relay: &Relay, subscriber: &RingSubscriber) -> Result<(), BridgeError> {
    let writer = ControllerHostWriter::open(relay.names, "auvms-bridge-state")?;
    let counters = &relay.counters.state;
    let mut seq = SeqTracker::default();
    while !relay.halted() {
        let Some(sample) = next_sample(subscriber, "states")? else {
            continue;
        };
        if let Some(state) = receive::<PlantState>(&sample, counters, &mut seq) {
            if writer.publish_state(&state).is_err() {
                counters.publish_failures.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
    Ok(())
}

/// The plant's host: commands from the link to the plant, then the telemetry waiting.
fn commands_in(
    relay: &Relay,
    commands: &RingSubscriber,
    telemetry: &RingSubscriber,
) -> Result<(), BridgeError> {
    let writer = PlantHostWriter::open(relay.names, "auvms-bridge-command")?;
    let counters = relay.counters;
    let mut command_seq = SeqTracker::default();
    let mut telemetry_seq = SeqTracker::default();
    while !relay.halted() {
        if let Some(sample) = next_sample(commands, "commands")? {
            if let Some(mut command) =
                receive::<ControlCommand>(&sample, &counters.command, &mut command_seq)
            {
                let answered = (command.header.run_id, command.state_seq);
                if let Some(t) = relay.state_times.publish_time(answered.0, answered.1) {
                    command.state_publish_time_ns = t;
                }
                if writer.publish_command(&command).is_err() {
                    counters
                        .command
                        .publish_failures
                        .fetch_add(1, Ordering::Relaxed);
                }
            }
        }
        while let Some(sample) = telemetry
            .try_recv()
            .map_err(|e| link_closed("telemetry", e))?
        {
            if let Some(t) = receive::<Telemetry>(&sample, &counters.telemetry, &mut telemetry_seq)
            {
                if writer.publish_telemetry(&t).is_err() {
                    counters
                        .telemetry
                        .publish_failures
                        .fetch_add(1, Ordering::Relaxed);
                }
            }
        }
    }
    Ok(())
}

/// The newest sample on `subscriber`, waiting at most [`IDLE_POLL_NS`].
fn next_sample(
    subscriber: &RingSubscriber,
    what: &'static str,
) -> Result<Option<Sample>, BridgeError> {
    subscriber
        .recv_timeout(std::time::Duration::from_nanos(IDLE_POLL_NS))
        .map_err(|e| link_closed(what, e))
}

fn link_closed(what: &'static str, error: zenoh::Error) -> BridgeError {
    BridgeError::Zenoh {
        what: "receiving from the link",
        reason: format!("{what}: {error}"),
    }
}

/// Encodes `message` into `buffer` and puts it on the link.
fn send<T: WireMessage>(
    message: &T,
    buffer: &mut Vec<u8>,
    publisher: &Publisher<'static>,
    counters: &StreamCounters,
) {
    wire::encode(message, buffer);
    match publisher.put(buffer.as_slice()).wait() {
        Ok(()) => counters.sent.fetch_add(1, Ordering::Relaxed),
        Err(_) => counters.send_failures.fetch_add(1, Ordering::Relaxed),
    };
}

/// Decodes and checks a sample; counts it (or its refusal, or the messages skipped before
/// it) and re-stamps it as published on this host now.
fn receive<T: WireMessage>(
    sample: &Sample,
    counters: &StreamCounters,
    seq: &mut SeqTracker,
) -> Option<T> {
    let bytes = sample.payload().to_bytes();
    match wire::decode::<T>(&bytes) {
        Ok(mut message) => {
            let skipped = seq.note(message.header());
            if skipped > 0 {
                counters.gaps.fetch_add(skipped, Ordering::Relaxed);
            }
            counters.received.fetch_add(1, Ordering::Relaxed);
            message.header_mut().publish_time_ns = monotonic_now_ns();
            Some(message)
        }
        Err(error) => {
            counters.refuse(error);
            None
        }
    }
}

/// The plant's own publish times of its recent states, so that a command's
/// `state_publish_time_ns` (stamped on the controller's host) is put back in the plant's clock.
pub struct StateTimes {
    /// (run id, seq, publish time) by `seq % SLOTS`.
    slots: Mutex<[(u64, u64, u64); StateTimes::SLOTS]>,
}

impl StateTimes {
    /// States remembered: a command answers one of the last few states, or none.
    const SLOTS: usize = 64;

    pub fn new() -> Self {
        Self {
            slots: Mutex::new([(0, 0, 0); Self::SLOTS]),
        }
    }

    pub fn remember(&self, state: &PlantState) {
        let h = &state.header;
        if let Ok(mut slots) = self.slots.lock() {
            slots[(h.seq % Self::SLOTS as u64) as usize] = (h.run_id, h.seq, h.publish_time_ns);
        }
    }

    /// The plant's publish time of state `seq` of run `run_id`, if it is still remembered.
    pub fn publish_time(&self, run_id: u64, seq: u64) -> Option<u64> {
        let slots = self.slots.lock().ok()?;
        let (r, s, t) = slots[(seq % Self::SLOTS as u64) as usize];
        (r == run_id && s == seq && run_id != 0).then_some(t)
    }
}

impl Default for StateTimes {
    fn default() -> Self {
        Self::new()
    }
}
