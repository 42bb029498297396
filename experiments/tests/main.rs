//! Integration tests of `auvms-experiments`, one binary (one link) for all of them.

mod configs;
mod nelder_mead;
mod sensing_suites;
mod shard;
mod sweep;
mod tune;
