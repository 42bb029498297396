//! The controllers of the paper (section 3 and 5) and the real-time controller daemon.

pub mod config;
pub mod control;
pub mod inprocess;
pub mod ipc;
pub use plant_sim::serve::notify;
pub mod reference;
pub mod rt;
pub mod timing;
