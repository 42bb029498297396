//! The real-time side of the daemon: the control law per tick ([`law`]) and the loop
//! ([`control_loop`]).
//!
//! The clock, the tick schedule, the real-time set-up, the recycling allocator and the SIGTERM
//! flag are shared with the plant process and live in the lower crate, [`plant_sim::serve`]; they are re-exported here.

pub mod baseline;
pub mod boundary;
pub mod control_loop;
pub mod events;
pub mod law;
pub mod summary;

pub use plant_sim::serve::alloc;
pub use plant_sim::serve::clock::{Clock, MonotonicClock, TickSchedule};
pub use plant_sim::serve::rt_setup::{apply_to_current_thread, RtConfig, RtGuard, RtSetupError};
pub use plant_sim::serve::shutdown;
