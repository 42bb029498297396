//! The crate's integration tests, one binary (see the workspace's build-graph checks).

mod compute;
mod cyclictest;
mod daemon_run;
mod figure;
mod report;
mod timer;
