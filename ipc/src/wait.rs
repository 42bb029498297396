//! Waiting for the peer's event without spinning, to a `CLOCK_MONOTONIC` deadline.

use auvms_runtime::clock::{Clock, NS_PER_S};

use iceoryx2::prelude::*;

use crate::Listener;

/// How a wait for the peer's event ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventWait {
    /// The peer notified (consumed by [`wait_for_event_until`], left pending by
    /// [`wait_for_notification_until`]).
    Notified,
    /// `deadline_ns` passed without a notification.
    DeadlineReached,
    /// A signal interrupted the wait (the caller re-checks its stop flag).
    Interrupted,
}

/// Blocks until the peer notifies `listener` or `CLOCK_MONOTONIC` reaches `deadline_ns`,
/// whichever is first. Never spins.
///
/// iceoryx2's own timed waits are too coarse to bound a 1 ms tick on this kernel:
/// `Listener::timed_wait` rests on `SO_RCVTIMEO` (jiffies; 4 ms at `CONFIG_HZ=250`) and the
/// WaitSet on `epoll_wait` (whole milliseconds, and it allocates per wait). So this polls the
/// listener's file descriptor with `ppoll`, whose timeout is a high-resolution timer, and then
/// consumes the notifications with `try_wait`.
pub fn wait_for_event_until(
    listener: &Listener,
    clock: &impl Clock,
    deadline_ns: u64,
) -> EventWait {
    let woke = wait_for_notification_until(listener, clock, deadline_ns);
    if woke == EventWait::Notified {
        drain_events(listener);
    }
    woke
}

/// [`wait_for_event_until`] without consuming the notification it wakes for, so that the
/// caller can read the message first and consume the notifications after, off the path from
/// the peer's publish to the answer. The caller must [`drain_events`] before it waits again
/// (a pending notification makes the wait return at once), and must read once more after
/// draining before it waits: a message landing between its read and the drain leaves no
/// notification behind.
pub fn wait_for_notification_until(
    listener: &Listener,
    clock: &impl Clock,
    deadline_ns: u64,
) -> EventWait {
    // SAFETY: the descriptor stays open for the listener's lifetime, which outlives this call.
    let fd = unsafe { listener.file_descriptor().native_handle() };
    loop {
        let now = clock.now_ns();
        if now >= deadline_ns {
            return EventWait::DeadlineReached;
        }
        let remaining = deadline_ns - now;
        let timeout = libc::timespec {
            tv_sec: (remaining / NS_PER_S) as libc::time_t,
            tv_nsec: (remaining % NS_PER_S) as libc::c_long,
        };
        let mut poll_fd = libc::pollfd {
            fd,
            events: libc::POLLIN,
            revents: 0,
        };
        // SAFETY: one valid pollfd, a valid timespec, no signal mask change.
        let rc = unsafe { libc::ppoll(&mut poll_fd, 1, &timeout, std::ptr::null()) };
        match rc {
            0 => continue,
            n if n > 0 && poll_fd.revents & libc::POLLIN != 0 => return EventWait::Notified,
            n if n > 0 => {
                // POLLERR, POLLHUP or POLLNVAL without data: ppoll would report it again at
                // once, so sleep out the deadline instead of spinning on it.
                clock.sleep_until_ns(deadline_ns);
                return EventWait::DeadlineReached;
            }
            _ => {
                if std::io::Error::last_os_error().raw_os_error() == Some(libc::EINTR) {
                    return EventWait::Interrupted;
                }
                // A broken descriptor: sleep out the deadline instead of spinning on the error.
                clock.sleep_until_ns(deadline_ns);
                return EventWait::DeadlineReached;
            }
        }
    }
}

/// Consumes pending notifications without blocking.
pub fn drain_events(listener: &Listener) {
    let _ = listener.try_wait(|_| {});
}
