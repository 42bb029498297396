//! The `auvms` command is `main.rs` and `commands.rs` over the libraries: `auvms-eval`
//! (traces, metrics, cost, report), `auvms-experiments` (configs, tuning, sweeps),
//! `auvms-runner` (`auvms run`), `auvms-record`, `auvms-figures` and `auvms-bench`.
//!
//! This library only names, for the package's examples, the modules they use under the paths
//! they use them by.

pub use auvms_eval::{kinematics, metrics, trace};
pub use auvms_experiments::{configs, sweep};
