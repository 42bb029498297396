//! Experiments on in-process runs: the controller config each run uses ([`configs`]), the runs
//! themselves as traces ([`inprocess`]), tuning the laws' gains on the common cost
//! ([`tune`], with the [`nelder_mead`] optimiser, over a [`training`] set), and Monte Carlo
//! sweeps ([`sweep`]: the draws, the summaries; [`sweep_run`]: one whole sweep), sharded
//! across machines and merged back bit for bit ([`shard`]).

pub mod configs;
pub mod inprocess;
pub mod nelder_mead;
pub mod shard;
pub mod sweep;
pub mod sweep_run;
pub mod training;
pub mod tune;

/// The laws and gain sets a run compares, as [`configs`] reads them.
pub use auvms_eval::selection;
