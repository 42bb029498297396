//! A run's records as files other tools read: the telemetry [`csv`] of one run (one row per
//! tick, SI units), [`mcap`] files of every state, command and telemetry message (Foxglove,
//! the `mcap` CLI), and the [`recorder`] that writes a live deployment's messages to an MCAP
//! file as they come (`auvms record`).

pub mod csv;
pub mod mcap;
pub mod recorder;
