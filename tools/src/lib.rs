//! The `auvms` command's library: running the paper's tasks, recording, reporting, plotting,
//! benchmarking, tuning and sweeping. `main.rs` only parses arguments and maps errors.

pub mod plot;
