//! The crate's integration tests, one binary (see the workspace's build-graph checks).

mod cost;
mod kinematics;
mod metrics;
mod report;
mod selection;
mod timing;
mod trace;
