//! What the bridge counts: per stream (state, command, telemetry) and for the link.
//!
//! The relay threads only add to atomics and, once per stream, store the first refusal; the
//! bridge's main thread turns them into log lines. So the relay path formats and logs nothing.

use std::fmt;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;

use ipc_types::Header;

use crate::wire::WireError;

/// One stream's counters.
#[derive(Debug, Default)]
pub struct StreamCounters {
    /// Messages taken from iceoryx2 and put on the link.
    pub sent: AtomicU64,
    /// Puts the Zenoh session refused (a closed session; a full queue is dropped silently,
    /// and shows up as gaps on the receiving side).
    pub send_failures: AtomicU64,
    /// Messages received from the link and published on iceoryx2.
    pub received: AtomicU64,
    /// Received bytes that were not a message of this build (length, protocol version,
    /// message size), dropped.
    pub refused: AtomicU64,
    /// Sequence numbers skipped between two received messages of one run: messages lost
    /// anywhere between the sender's iceoryx2 service and here (superseded in a latest-value
    /// buffer, dropped by a congested link). For commands this also counts the controller's
    /// ticks that published none (the ticks before it goes SAFE for want of a state).
    pub gaps: AtomicU64,
    /// iceoryx2 publishes that failed on this host.
    pub publish_failures: AtomicU64,
    first_refusal: Mutex<Option<WireError>>,
    first_refusal_logged: AtomicBool,
}

impl StreamCounters {
    pub fn refuse(&self, error: WireError) {
        self.refused.fetch_add(1, Ordering::Relaxed);
        if let Ok(mut first) = self.first_refusal.lock() {
            first.get_or_insert(error);
        }
    }

    /// The first refusal, once: `Some` the first time it is asked after a refusal.
    pub fn take_first_refusal_to_log(&self) -> Option<WireError> {
        if self.first_refusal_logged.load(Ordering::Relaxed) {
            return None;
        }
        let first = *self.first_refusal.lock().ok()?;
        if first.is_some() {
            self.first_refusal_logged.store(true, Ordering::Relaxed);
        }
        first
    }

    fn snapshot(&self) -> StreamSnapshot {
        let get = |c: &AtomicU64| c.load(Ordering::Relaxed);
        StreamSnapshot {
            sent: get(&self.sent),
            send_failures: get(&self.send_failures),
            received: get(&self.received),
            refused: get(&self.refused),
            gaps: get(&self.gaps),
            publish_failures: get(&self.publish_failures),
        }
    }
}

/// Everything the bridge counts.
#[derive(Debug, Default)]
pub struct Counters {
    pub state: StreamCounters,
    pub command: StreamCounters,
    pub telemetry: StreamCounters,
    /// Times the other host's bridge went out of reach (its liveliness token vanished).
    pub link_losses: AtomicU64,
    /// Whether the other host's bridge is reachable now.
    pub link_up: AtomicBool,
}

impl Counters {
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            state: self.state.snapshot(),
            command: self.command.snapshot(),
            telemetry: self.telemetry.snapshot(),
            link_losses: self.link_losses.load(Ordering::Relaxed),
            link_up: self.link_up.load(Ordering::Relaxed),
        }
    }
}

/// One stream's counts at one moment.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StreamSnapshot {
    pub sent: u64,
    pub send_failures: u64,
    pub received: u64,
    pub refused: u64,
    pub gaps: u64,
    pub publish_failures: u64,
}

/// All counts at one moment.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Snapshot {
    pub state: StreamSnapshot,
    pub command: StreamSnapshot,
    pub telemetry: StreamSnapshot,
    pub link_losses: u64,
    pub link_up: bool,
}

impl fmt::Display for StreamSnapshot {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} sent", self.sent)?;
        if self.send_failures > 0 {
            write!(f, " ({} failed)", self.send_failures)?;
        }
        write!(f, ", {} received", self.received)?;
        if self.refused > 0 {
            write!(f, ", {} refused", self.refused)?;
        }
        if self.gaps > 0 {
            write!(f, ", {} lost", self.gaps)?;
        }
        if self.publish_failures > 0 {
            write!(f, ", {} not published", self.publish_failures)?;
        }
        Ok(())
    }
}

impl fmt::Display for Snapshot {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "state: {}; command: {}; telemetry: {}; link {}, lost {} times",
            self.state,
            self.command,
            self.telemetry,
            if self.link_up { "up" } else { "down" },
            self.link_losses
        )
    }
}

/// Follows one stream's sequence numbers and counts the ones skipped.
#[derive(Debug, Default, Clone, Copy)]
pub struct SeqTracker {
    last: Option<(u64, u64)>,
}

impl SeqTracker {
    /// Notes `header`; returns how many sequence numbers of its run were skipped since the
    /// last one (0 at a run's first message, and when the sequence restarts).
    pub fn note(&mut self, header: &Header) -> u64 {
        let skipped = match self.last {
            Some((run_id, seq)) if run_id == header.run_id && header.seq > seq => {
                header.seq - seq - 1
            }
            _ => 0,
        };
        self.last = Some((header.run_id, header.seq));
        skipped
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_types::PlantState;

    fn header(run_id: u64, seq: u64) -> Header {
        Header::new::<PlantState>(run_id, seq, 0)
    }

    #[test]
    fn skipped_sequence_numbers_of_one_run_are_counted() {
        let mut t = SeqTracker::default();
        assert_eq!(t.note(&header(1, 0)), 0);
        assert_eq!(t.note(&header(1, 1)), 0);
        assert_eq!(t.note(&header(1, 5)), 3);
    }

    #[test]
    fn a_new_run_or_a_restart_is_not_a_loss() {
        let mut t = SeqTracker::default();
        t.note(&header(1, 100));
        assert_eq!(t.note(&header(2, 7)), 0);
        assert_eq!(t.note(&header(2, 3)), 0);
    }

    #[test]
    fn the_first_refusal_is_handed_out_once() {
        let c = StreamCounters::default();
        assert_eq!(c.take_first_refusal_to_log(), None);
        let error = WireError::Length {
            kind: "state",
            expected: 424,
            received: 1,
        };
        c.refuse(error);
        c.refuse(error);
        assert_eq!(c.take_first_refusal_to_log(), Some(error));
        assert_eq!(c.take_first_refusal_to_log(), None);
        assert_eq!(c.refused.load(Ordering::Relaxed), 2);
    }
}
