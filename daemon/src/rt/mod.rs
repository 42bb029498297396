//! The real-time side of the daemon: the control law ([`law`]), one tick of it with its
//! boundaries ([`tick`], shared with the in-process runner), the ports it needs ([`io`]) and
//! the loop ([`control_loop`]), a reference from outside ([`external`]), and its answers to operators ([`control`], `auvms ctl`).
//!
//! The clock, the tick schedule, the real-time set-up, the recycling allocator and the SIGTERM
//! flag are shared with the plant process and live in `auvms-runtime`.

pub mod actuators;
pub mod baseline;
pub mod boundary;
pub mod control;
pub mod control_loop;
pub mod events;
pub mod external;
pub mod failsafe;
pub mod io;
pub mod law;
pub mod peer;
pub mod tick;
