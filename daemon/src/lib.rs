//! The 1 kHz controller daemon `auvms-controller`: the control loop over iceoryx2, its
//! boundaries (state checks, command guard), timing statistics and config.
//!
//! The control laws are in `auvms-control`; what the loop runs on (clock, RT set-up,
//! allocator, shutdown, sd_notify) in `auvms-runtime`; the ports in `auvms-ipc`. The daemon
//! never links the plant simulator.

pub mod config;
pub mod rt;
pub mod timing;
