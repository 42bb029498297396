//! The plant as a process: `auvms-plant serve` publishes the plant's state over iceoryx2 and
//! applies the controller's commands, in real time (its own 1 kHz clock) or in lockstep.
//!
//! * [`process`]: the serve loop.
//! * [`config`]: the plant process's config file.
//! * [`inject`]: faults injected into a run (freeze, crash, NaN).
//! * [`state`]: the state message built from what the plant reports.

pub mod config;
pub mod inject;
pub mod process;
pub mod state;
