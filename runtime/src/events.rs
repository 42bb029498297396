//! What a real-time loop has to say, said by another thread: the loop posts a plain `Copy`
//! event into a bounded queue allocated at start-up and never formats or writes a log line
//! itself; a normal-priority thread logs each event with the function it was given, or, rate
//! limited ([`EventLog::start_rate_limited`]), at most one line a second per kind of event
//! with the count of those it did not log, so that the log grows with time, not with the
//! host's noise.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// A rate-limited log writes at most one line per kind of event this often.
pub const LINE_INTERVAL: Duration = Duration::from_secs(1);

/// One line of a rate-limited log: an event, and how many more of its kind came since the
/// kind's previous line without a line of their own.
pub type Line<E> = (E, u64);

/// The rate limit of one kind of event.
#[derive(Debug)]
struct Kind<E> {
    name: &'static str,
    last_line: Instant,
    /// Events since the last line, not logged; the latest of them.
    unlogged: u64,
    latest: Option<E>,
}

/// At most one line per kind per `interval`; the events in between are counted, and the
/// latest of them is logged with the count once the interval has passed.
#[derive(Debug)]
pub struct RateLimiter<E> {
    interval: Duration,
    kinds: Vec<Kind<E>>,
}

impl<E: Copy> RateLimiter<E> {
    pub fn new(interval: Duration) -> Self {
        Self {
            interval,
            kinds: Vec::new(),
        }
    }

    /// `event` of kind `name` at `now`: the line to write now, if any.
    pub fn offer(&mut self, name: &'static str, event: E, now: Instant) -> Option<Line<E>> {
        let Some(kind) = self.kinds.iter_mut().find(|k| k.name == name) else {
            self.kinds.push(Kind {
                name,
                last_line: now,
                unlogged: 0,
                latest: None,
            });
            return Some((event, 0));
        };
        if now.duration_since(kind.last_line) >= self.interval {
            let line = (event, kind.unlogged);
            kind.last_line = now;
            kind.unlogged = 0;
            kind.latest = None;
            Some(line)
        } else {
            kind.unlogged += 1;
            kind.latest = Some(event);
            None
        }
    }

    /// The lines due at `now` (every one held back, when `all`): per kind whose interval has
    /// passed, its latest unlogged event with the count of the others.
    pub fn due(&mut self, now: Instant, all: bool) -> Vec<Line<E>> {
        let interval = self.interval;
        self.kinds
            .iter_mut()
            .filter(|k| all || now.duration_since(k.last_line) >= interval)
            .filter_map(|k| {
                let event = k.latest.take()?;
                let others = k.unlogged - 1;
                k.unlogged = 0;
                k.last_line = now;
                Some((event, others))
            })
            .collect()
    }
}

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
        Self::spawn(name, move |receiver| {
            for event in receiver {
                log(&event);
            }
        })
    }

    /// Starts the logging thread `name`, rate limited: each event's kind is `kind(event)`,
    /// and `log` gets at most one event per kind per [`LINE_INTERVAL`], with the count of
    /// those of its kind it was not given since (the latest of them follows, with its count,
    /// once the interval has passed, or when the log is dropped).
    pub fn start_rate_limited(
        name: &str,
        kind: fn(&E) -> &'static str,
        log: fn(&E, u64),
    ) -> std::io::Result<Self>
    where
        E: Copy,
    {
        Self::spawn(name, move |receiver| {
            let mut limiter = RateLimiter::new(LINE_INTERVAL);
            loop {
                let received = receiver.recv_timeout(LINE_INTERVAL);
                let now = Instant::now();
                if let Ok(event) = received {
                    if let Some((event, others)) = limiter.offer(kind(&event), event, now) {
                        log(&event, others);
                    }
                }
                let ended = matches!(received, Err(RecvTimeoutError::Disconnected));
                for (event, others) in limiter.due(now, ended) {
                    log(&event, others);
                }
                if ended {
                    break;
                }
            }
        })
    }

    /// The queue, and the thread `name` (at normal priority) that runs `drain` on its
    /// receiving end and then says how many events the queue dropped.
    fn spawn(
        name: &str,
        drain: impl FnOnce(Receiver<E>) + Send + 'static,
    ) -> std::io::Result<Self> {
        let (sender, receiver): (SyncSender<E>, Receiver<E>) = mpsc::sync_channel(QUEUE);
        let dropped = Arc::new(AtomicU64::new(0));
        let lost = Arc::clone(&dropped);
        let thread = std::thread::Builder::new()
            .name(name.into())
            .spawn(move || {
                crate::rt_setup::demote_current_thread();
                drain(receiver);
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
    fn a_kind_gets_one_line_per_interval_and_the_rest_are_counted() {
        let start = Instant::now();
        let at = |ms: u64| start + Duration::from_millis(ms);
        let mut limiter = RateLimiter::new(Duration::from_secs(1));
        assert_eq!(limiter.offer("safe", 0, at(0)), Some((0, 0)));
        // 99 more within the second: no line, and no other kind is held back by them.
        for i in 1..100 {
            assert_eq!(limiter.offer("safe", i, at(i * 5)), None);
        }
        assert_eq!(limiter.offer("back", 500, at(600)), Some((500, 0)));
        assert!(limiter.due(at(999), false).is_empty());
        // The second is over: the latest with the count of the 98 others.
        assert_eq!(limiter.due(at(1000), false), vec![(99, 98)]);
        assert!(limiter.due(at(1500), false).is_empty());
        // The next event of the kind, a second after that line, is logged at once.
        assert_eq!(limiter.offer("safe", 200, at(2000)), Some((200, 0)));
        assert_eq!(limiter.offer("safe", 201, at(2001)), None);
        assert_eq!(limiter.offer("safe", 202, at(3001)), Some((202, 1)));
    }

    #[test]
    fn dropping_the_log_writes_what_was_held_back() {
        let start = Instant::now();
        let mut limiter = RateLimiter::new(Duration::from_secs(1));
        limiter.offer("safe", 1, start);
        limiter.offer("safe", 2, start);
        limiter.offer("safe", 3, start);
        assert_eq!(limiter.due(start, true), vec![(3, 1)]);
    }

    static LINES: AtomicUsize = AtomicUsize::new(0);
    static COUNTED: AtomicUsize = AtomicUsize::new(0);

    fn count_lines(_: &usize, others: u64) {
        LINES.fetch_add(1, Ordering::Relaxed);
        COUNTED.fetch_add(1 + others as usize, Ordering::Relaxed);
    }

    #[test]
    fn a_burst_of_one_kind_is_two_lines_that_count_every_event() {
        let log = EventLog::start_rate_limited("test-limited", |_| "kind", count_lines).unwrap();
        for i in 0..50 {
            log.post(i);
        }
        drop(log);
        assert_eq!(LINES.load(Ordering::Relaxed), 2);
        assert_eq!(COUNTED.load(Ordering::Relaxed), 50);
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
