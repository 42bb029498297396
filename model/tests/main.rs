//! The crate's integration tests, one binary (see the workspace's build-graph checks).

mod mass;
mod spatial;
