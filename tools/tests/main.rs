//! Integration tests of `auvms-tools`, one binary (one link) for all of them.

mod allocate;
mod bench_json;
mod cli;
mod mcap_files;
mod sweep_shards;
