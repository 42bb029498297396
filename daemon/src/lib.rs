//! The controllers of the paper (section 3 and 5) and the real-time controller daemon.

pub mod control;
pub mod reference;
pub mod timing;
