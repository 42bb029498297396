//! What the loop has to say (it went SAFE, it left SAFE), said by another thread: the loop
//! posts a plain `Copy` event into a bounded queue allocated at start-up and never formats or
//! writes a log line itself.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;

use super::boundary::StateRejection;

/// Events waiting to be logged; the loop drops (and counts) events beyond this.
const QUEUE: usize = 64;

/// Why the controller went SAFE.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SafeCause {
    /// No fresh state for this many ticks in a row.
    NoFreshState { ticks: u32 },
    /// The last states were refused; the latest reason.
    Refused(StateRejection),
    /// The law's output was not finite.
    NonFiniteCommand,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LoopEvent {
    SafeEntered {
        run_id: u64,
        tick: u64,
        cause: SafeCause,
    },
    SafeLeft {
        run_id: u64,
        tick: u64,
    },
}

fn log(event: &LoopEvent) {
    match *event {
        LoopEvent::SafeEntered {
            run_id,
            tick,
            cause,
        } => {
            match cause {
                SafeCause::NoFreshState { ticks } => {
                    tracing::warn!("run {run_id} tick {tick}: SAFE (zero force): no fresh state for {ticks} ticks")
                }
                SafeCause::Refused(rejection) => {
                    tracing::warn!(
                        "run {run_id} tick {tick}: SAFE (zero force): states refused ({rejection})"
                    )
                }
                SafeCause::NonFiniteCommand => {
                    tracing::warn!("run {run_id} tick {tick}: SAFE (zero force): the law's output was not finite")
                }
            }
        }
        LoopEvent::SafeLeft { run_id, tick } => {
            tracing::info!(
                "run {run_id} tick {tick}: fresh states again, leaving SAFE (bumpless restart)"
            )
        }
    }
}

/// The queue and the thread that logs its events; dropping it logs what is left and joins.
pub struct EventLog {
    sender: Option<SyncSender<LoopEvent>>,
    dropped: Arc<AtomicU64>,
    thread: Option<JoinHandle<()>>,
}

impl EventLog {
    pub fn start() -> std::io::Result<Self> {
        let (sender, receiver): (SyncSender<LoopEvent>, Receiver<LoopEvent>) =
            mpsc::sync_channel(QUEUE);
        let dropped = Arc::new(AtomicU64::new(0));
        let lost = Arc::clone(&dropped);
        let thread = std::thread::Builder::new()
            .name("loop-events".into())
            .spawn(move || {
                auvms_runtime::rt_setup::demote_current_thread();
                for event in receiver {
                    log(&event);
                }
                let lost = lost.load(Ordering::Relaxed);
                if lost > 0 {
                    tracing::warn!("{lost} loop events were not logged (queue full)");
                }
            })?;
        Ok(Self {
            sender: Some(sender),
            dropped,
            thread: Some(thread),
        })
    }

    /// Hands `event` to the logging thread without waiting for it or allocating (the queue is
    /// a fixed array); a full queue drops it and counts it. Waking the logging thread, when it
    /// sleeps in `recv`, takes the channel's waker lock and one futex wake; that thread holds
    /// the lock only to register or deregister itself, and this happens once per SAFE
    /// transition, not per tick.
    pub fn post(&self, event: LoopEvent) {
        if let Some(sender) = &self.sender {
            if let Err(TrySendError::Full(_)) = sender.try_send(event) {
                self.dropped.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}

impl Drop for EventLog {
    fn drop(&mut self) {
        self.sender.take();
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}
