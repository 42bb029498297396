//! The plant as a process: `auvms-plant serve` publishes the simulated state over iceoryx2 and
//! applies the controller's commands, in real time (its own 1 kHz clock) or in lockstep.
//!
//! Also home of what both processes share and the plant crate, being the lower crate of the
//! two, can offer the daemon: the clock and tick schedule, the real-time set-up, the recycling
//! allocator, the SIGTERM flag and the service definitions.

pub mod alloc;
pub mod clock;
pub mod config;
pub mod inject;
pub mod mode;
pub mod notify;
pub mod process;
pub mod rt_setup;
pub mod services;
pub mod shutdown;
pub mod state;

pub use mode::LoopMode;
