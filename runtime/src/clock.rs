//! Time for the 1 kHz loops: a [`Clock`] to read `CLOCK_MONOTONIC` and sleep to an absolute
//! deadline, and a [`TickSchedule`] that turns a tick grid into deadlines and skips missed ones.
//!
//! Both processes stamp messages with the same `CLOCK_MONOTONIC`, so a timestamp written by one
//! is comparable with a reading taken by the other.

/// Nanoseconds in one second.
pub const NS_PER_S: u64 = 1_000_000_000;

/// A source of monotonic time that can sleep to an absolute deadline.
///
/// The real-time loops use [`MonotonicClock`]; tests inject a [`MockClock`], which does not
/// sleep.
pub trait Clock {
    /// Now, in ns since an arbitrary fixed origin.
    fn now_ns(&self) -> u64;

    /// Sleeps until `deadline_ns` (absolute, same origin as [`Clock::now_ns`]) and returns the
    /// time of waking. Returns at once when the deadline has passed.
    fn sleep_until_ns(&self, deadline_ns: u64) -> u64;
}

/// `CLOCK_MONOTONIC`, sleeping with `clock_nanosleep(TIMER_ABSTIME)`: an absolute deadline does
/// not drift by the time spent computing, and a sleep interrupted by a signal resumes towards
/// the same deadline.
#[derive(Debug, Clone, Copy, Default)]
pub struct MonotonicClock;

impl MonotonicClock {
    pub fn new() -> Self {
        Self
    }
}

/// A clock that only moves when told to: `now_ns` reads a cell, and sleeping jumps straight to
/// the deadline. Tests drive a loop with it tick by tick, at no cost in wall time, and can make
/// time jump (a stall) where they want one.
#[derive(Debug, Default)]
pub struct MockClock {
    now_ns: std::cell::Cell<u64>,
}

impl MockClock {
    /// A clock reading `now_ns`.
    pub fn starting_at(now_ns: u64) -> Self {
        Self {
            now_ns: std::cell::Cell::new(now_ns),
        }
    }

    /// Moves the clock `by_ns` forward.
    pub fn advance_ns(&self, by_ns: u64) {
        self.now_ns.set(self.now_ns.get().saturating_add(by_ns));
    }

    /// Moves the clock forward to `t_ns`; a time in the past leaves it where it is (it is
    /// monotonic).
    pub fn advance_to_ns(&self, t_ns: u64) {
        self.now_ns.set(self.now_ns.get().max(t_ns));
    }
}

impl Clock for MockClock {
    fn now_ns(&self) -> u64 {
        self.now_ns.get()
    }

    fn sleep_until_ns(&self, deadline_ns: u64) -> u64 {
        self.advance_to_ns(deadline_ns);
        self.now_ns.get()
    }
}

/// `CLOCK_MONOTONIC` now, ns.
pub fn monotonic_now_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * NS_PER_S + ts.tv_nsec as u64
}

impl Clock for MonotonicClock {
    fn now_ns(&self) -> u64 {
        monotonic_now_ns()
    }

    fn sleep_until_ns(&self, deadline_ns: u64) -> u64 {
        let ts = libc::timespec {
            tv_sec: (deadline_ns / NS_PER_S) as libc::time_t,
            tv_nsec: (deadline_ns % NS_PER_S) as libc::c_long,
        };
        loop {
            // SAFETY: `ts` is a valid timespec; the remainder pointer may be null with
            // TIMER_ABSTIME.
            let rc = unsafe {
                libc::clock_nanosleep(
                    libc::CLOCK_MONOTONIC,
                    libc::TIMER_ABSTIME,
                    &ts,
                    std::ptr::null_mut(),
                )
            };
            // EINTR: a signal arrived (SIGTERM sets a flag the loop reads after waking); the
            // deadline is absolute, so sleeping again is exact. No other error can happen with
            // a valid timespec.
            if rc != libc::EINTR {
                break;
            }
        }
        monotonic_now_ns()
    }
}

/// A grid of ticks `t_k = origin + k * period` and the next tick to serve.
///
/// A tick that is already in the past when the loop gets to it is a missed deadline: the
/// schedule skips to the first tick still in the future instead of running the missed ones in a
/// burst.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TickSchedule {
    origin_ns: u64,
    period_ns: u64,
    next_tick: u64,
}

impl TickSchedule {
    /// The grid through `origin_ns`; the first tick served is tick 0, at `origin_ns`.
    pub fn new(origin_ns: u64, period_ns: u64) -> Self {
        Self {
            origin_ns,
            period_ns: period_ns.max(1),
            next_tick: 0,
        }
    }

    /// The grid through `origin_ns`, its next tick the first one after `now_ns`.
    pub fn starting_after(origin_ns: u64, period_ns: u64, now_ns: u64) -> Self {
        let mut schedule = Self::new(origin_ns, period_ns);
        if now_ns >= origin_ns {
            schedule.next_tick = (now_ns - origin_ns) / schedule.period_ns + 1;
        }
        schedule
    }

    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// Index of the next tick to serve.
    pub fn next_tick(&self) -> u64 {
        self.next_tick
    }

    /// Deadline of the next tick to serve.
    pub fn next_deadline_ns(&self) -> u64 {
        self.deadline_ns(self.next_tick)
    }

    /// Deadline of tick `k`.
    pub fn deadline_ns(&self, k: u64) -> u64 {
        self.origin_ns + k * self.period_ns
    }

    /// Moves the grid to `origin_ns`, keeping the index of the next tick (a better estimate of
    /// a peer's grid arrived).
    pub fn realign(&mut self, origin_ns: u64) {
        self.origin_ns = origin_ns;
    }

    /// Marks the next tick served and moves on to the first tick whose deadline is after
    /// `now_ns`. Returns how many ticks were skipped because their deadline had already passed
    /// (missed deadlines).
    pub fn advance(&mut self, now_ns: u64) -> u64 {
        let following = self.next_tick + 1;
        let first_future = if now_ns < self.origin_ns {
            0
        } else {
            (now_ns - self.origin_ns) / self.period_ns + 1
        };
        let next = following.max(first_future);
        self.next_tick = next;
        next - following
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PERIOD_NS: u64 = 1_000_000;
    const ORIGIN_NS: u64 = 5_000_000;

    #[test]
    fn deadlines_lie_on_the_grid() {
        let schedule = TickSchedule::new(ORIGIN_NS, PERIOD_NS);
        assert_eq!(schedule.deadline_ns(0), ORIGIN_NS);
        assert_eq!(schedule.deadline_ns(7), ORIGIN_NS + 7 * PERIOD_NS);
    }

    #[test]
    fn a_tick_finished_in_time_moves_to_the_following_tick() {
        let mut schedule = TickSchedule::new(ORIGIN_NS, PERIOD_NS);
        let missed = schedule.advance(ORIGIN_NS + 100_000);
        assert_eq!(missed, 0);
        assert_eq!(schedule.next_tick(), 1);
    }

    #[test]
    fn a_late_tick_skips_to_the_next_future_deadline_without_a_burst() {
        let mut schedule = TickSchedule::new(ORIGIN_NS, PERIOD_NS);
        // Tick 0 ran until 3.5 periods after its deadline: ticks 1, 2 and 3 are gone.
        let missed = schedule.advance(ORIGIN_NS + 3 * PERIOD_NS + PERIOD_NS / 2);
        assert_eq!(missed, 3);
        assert_eq!(schedule.next_tick(), 4);
        assert!(schedule.next_deadline_ns() > ORIGIN_NS + 3 * PERIOD_NS + PERIOD_NS / 2);
    }

    #[test]
    fn finishing_exactly_on_the_next_deadline_counts_that_deadline_as_missed() {
        let mut schedule = TickSchedule::new(ORIGIN_NS, PERIOD_NS);
        assert_eq!(schedule.advance(ORIGIN_NS + PERIOD_NS), 1);
        assert_eq!(schedule.next_tick(), 2);
    }

    #[test]
    fn a_schedule_started_late_begins_at_the_first_future_tick() {
        let schedule = TickSchedule::starting_after(ORIGIN_NS, PERIOD_NS, ORIGIN_NS + PERIOD_NS);
        assert_eq!(schedule.next_tick(), 2);
        let early = TickSchedule::starting_after(ORIGIN_NS, PERIOD_NS, ORIGIN_NS - 1);
        assert_eq!(early.next_tick(), 0);
    }

    #[test]
    fn the_mock_clock_sleeps_by_jumping_to_the_deadline() {
        let clock = MockClock::starting_at(ORIGIN_NS);
        assert_eq!(
            clock.sleep_until_ns(ORIGIN_NS + PERIOD_NS),
            ORIGIN_NS + PERIOD_NS
        );
        assert_eq!(clock.now_ns(), ORIGIN_NS + PERIOD_NS);
    }

    #[test]
    fn the_mock_clock_never_goes_backwards() {
        let clock = MockClock::starting_at(ORIGIN_NS);
        clock.advance_ns(3 * PERIOD_NS);
        assert_eq!(clock.sleep_until_ns(ORIGIN_NS), ORIGIN_NS + 3 * PERIOD_NS);
        clock.advance_to_ns(ORIGIN_NS + PERIOD_NS);
        assert_eq!(clock.now_ns(), ORIGIN_NS + 3 * PERIOD_NS);
    }

    #[test]
    fn the_monotonic_clock_does_not_go_backwards_and_sleeps_to_the_deadline() {
        let clock = MonotonicClock::new();
        let start = clock.now_ns();
        let woke = clock.sleep_until_ns(start + 200_000);
        assert!(woke >= start + 200_000);
    }
}
