//! A fixed-size latest-value slot between a real-time thread and a Zenoh thread.
//!
//! A ROS 2 plant's methods run on the serve loop's real-time thread, Zenoh's receiving and
//! sending on its own threads. Between them is one value, overwritten by the newest, with a
//! count of the values put: no queue that a slow side could grow, no allocation after
//! construction (the value is `Copy`, its storage inline), and a reader that only ever wants
//! the newest sample (the loop acts on the latest state, the robot on the latest command) gets
//! exactly that. The lock is held only to copy the value in or out (a few hundred bytes), so
//! the real-time side waits on the other at most that long; it waits for a *new* value with a
//! bound ([`Latest::wait_newer`]), never on the network.

use std::sync::{Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// The newest value put and how many were put.
#[derive(Debug)]
pub struct Latest<T: Copy> {
    slot: Mutex<(u64, Option<T>)>,
    changed: Condvar,
}

impl<T: Copy> Default for Latest<T> {
    fn default() -> Self {
        Self {
            slot: Mutex::new((0, None)),
            changed: Condvar::new(),
        }
    }
}

impl<T: Copy> Latest<T> {
    fn lock(&self) -> MutexGuard<'_, (u64, Option<T>)> {
        // A panic while copying a `Copy` value cannot leave it half-written: the poison is
        // meaningless here.
        self.slot.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Replaces the value and wakes a waiting reader.
    pub fn put(&self, value: T) {
        let mut slot = self.lock();
        slot.0 += 1;
        slot.1 = Some(value);
        drop(slot);
        self.changed.notify_all();
    }

    /// The newest value and its count (1 for the first value put), if any was put.
    pub fn newest(&self) -> Option<(u64, T)> {
        let slot = self.lock();
        slot.1.map(|v| (slot.0, v))
    }

    /// The newest value once its count is beyond `seen`, waiting at most `timeout`; `None`
    /// when none newer came in time.
    pub fn wait_newer(&self, seen: u64, timeout: Duration) -> Option<(u64, T)> {
        let deadline = Instant::now() + timeout;
        let mut slot = self.lock();
        loop {
            if slot.0 > seen {
                return slot.1.map(|v| (slot.0, v));
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return None;
            }
            slot = self
                .changed
                .wait_timeout(slot, left)
                .unwrap_or_else(|e| e.into_inner())
                .0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    #[test]
    fn the_newest_value_wins_and_is_counted() {
        let slot = Latest::default();
        assert_eq!(slot.newest(), None);
        slot.put(1.5);
        slot.put(2.5);
        assert_eq!(slot.newest(), Some((2, 2.5)));
        assert_eq!(slot.wait_newer(1, Duration::ZERO), Some((2, 2.5)));
        let started = Instant::now();
        assert_eq!(slot.wait_newer(2, Duration::from_millis(20)), None);
        assert!(started.elapsed() >= Duration::from_millis(20));
    }

    #[test]
    fn a_waiting_reader_wakes_for_a_value_put_by_another_thread() {
        let slot = Arc::new(Latest::default());
        let writer = {
            let slot = Arc::clone(&slot);
            std::thread::spawn(move || {
                std::thread::sleep(Duration::from_millis(10));
                slot.put(7u32);
            })
        };
        let started = Instant::now();
        assert_eq!(slot.wait_newer(0, Duration::from_secs(5)), Some((1, 7)));
        assert!(started.elapsed() < Duration::from_secs(2));
        writer.join().unwrap();
    }
}
