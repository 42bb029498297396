//! The real-time side of the daemon: the control law per tick ([`law`]) and the loop
//! ([`control_loop`]).
//!
//! The clock, the tick schedule, the real-time set-up, the recycling allocator and the SIGTERM
//! flag are shared with the plant process and live in `auvms-runtime`.

pub mod baseline;
pub mod boundary;
pub mod control_loop;
pub mod events;
pub mod law;
pub mod summary;
