//! Integration tests of `auvms-control`, one binary (one link) for all of them.
//! Apart, each in a binary of its own: `control_alloc.rs` (counting global allocator).

mod control_closed_loop;
mod control_config;
mod control_fuzzy;
mod control_support;
mod control_switch;
