//! What the AUVMS stack's real-time loops run on, shared by the controller daemon and the plant
//! process and free of both: time, scheduling and the process around a loop.
//!
//! * [`clock`]: the [`Clock`](clock::Clock) a loop asks (`CLOCK_MONOTONIC`, or a mock that
//!   tests drive) and the [`TickSchedule`](clock::TickSchedule) of absolute deadlines.
//! * [`rt_setup`]: SCHED_FIFO, CPU pinning, `mlockall`, the DMA-latency hold; warn or require.
//! * [`alloc`]: the recycling allocator that keeps a loop thread off the heap.
//! * [`shutdown`]: the SIGTERM / SIGINT flag.
//! * [`notify`]: systemd's `READY=1` and watchdog pings that follow the loop's progress.
//! * [`events`]: a loop's transitions logged by another thread, off the hot path.
//! * [`host`]: the host's steal time over a run (`/proc/stat`).
//! * [`logging`]: the binaries' log set-up (colour only on a terminal).
//! * [`mode`]: how the two processes pace each other ([`LoopMode`]).

pub mod alloc;
pub mod clock;
pub mod events;
pub mod host;
pub mod logging;
pub mod mode;
pub mod notify;
pub mod rt_setup;
pub mod shutdown;

pub use clock::{Clock, MockClock, MonotonicClock, TickSchedule};
pub use mode::LoopMode;
