//! The crate's tests, one binary (see the workspace's build-graph checks). Apart, in a binary of
//! its own: `no_allocation.rs` (counting global allocator).

mod allocation;
mod dynamics;
mod file;
mod support;
