//! The `auvms` command's library: running the paper's tasks, recording, reporting, plotting,
//! benchmarking, tuning and sweeping. `main.rs` only parses arguments and maps errors.

pub mod bench;
pub mod clock;
pub mod commands;
pub mod configs;
pub mod cost;
pub mod csv;
pub mod ctl;
pub mod figures;
pub mod kinematics;
pub mod mcap;
pub mod metrics;
pub mod nelder_mead;
pub mod outputs;
pub mod plot;
pub mod record;
pub mod report;
pub mod run;
pub mod selection;
pub mod shard;
pub mod sweep;
pub mod timing;
pub mod trace;
pub mod tune;
