//! Integration tests of `auvms-plant`, one binary (one link) for all of them.
//! Apart, each in a binary of its own: `no_allocation.rs` (counting global allocator).

mod conformance;
mod simulate_cli;
