//! What a real-time loop has to say, said by another thread: the loop posts a plain `Copy`
//! event into a bounded queue allocated at start-up and never formats or writes a log line
//! itself; a normal-priority thread logs each event with the function it was given.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;

/// Events waiting to be logged; the loop drops (and counts) events beyond this.
pub const QUEUE: usize = 64;

/// The queue and the thread that logs its events; dropping it logs what is left and joins.
pub struct EventLog<E: Send + 'static> {
    sender: Option<SyncSender<E>>,
    dropped: Arc<AtomicU64>,
    thread: Option<JoinHandle<()>>,
}

impl<E: Send + 'static> EventLog<E> {
    /// Starts the logging thread `name`, which hands every event to `log`.
    pub fn start(name: &str, log: fn(&E)) -> std::io::Result<Self> {
        let (sender, receiver): (SyncSender<E>, Receiver<E>) = mpsc::sync_channel(QUEUE);
        let dropped = Arc::new(AtomicU64::new(0));
        let lost = Arc::clone(&dropped);
        let thread = std::thread::Builder::new()
            .name(name.into())
            .spawn(move || {
                crate::rt_setup::demote_current_thread();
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
    /// the lock only to register or deregister itself, and a loop posts on transitions, not
    /// every tick.
    pub fn post(&self, event: E) {
        if let Some(sender) = &self.sender {
            if let Err(TrySendError::Full(_)) = sender.try_send(event) {
                self.dropped.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}

impl<E: Send + 'static> Drop for EventLog<E> {
    fn drop(&mut self) {
        self.sender.take();
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicUsize;

    static LOGGED: AtomicUsize = AtomicUsize::new(0);

    fn count(value: &usize) {
        LOGGED.fetch_add(*value, Ordering::Relaxed);
    }

    #[test]
    fn every_posted_event_is_logged_by_the_time_the_log_is_dropped() {
        let log = EventLog::start("test-events", count).unwrap();
        for _ in 0..10 {
            log.post(3_usize);
        }
        drop(log);
        assert_eq!(LOGGED.load(Ordering::Relaxed), 30);
    }
}
