//! What one run measured, from its per-tick telemetry: the [`trace`] every source of a run
//! produces, the tracking, energy and observer [`metrics`] on the plant's true state, the
//! one tuning [`cost`] every law is tuned by, the end effector's [`kinematics`], the
//! [`timing`] percentiles of the controller's own measurements, the comparison [`report`] of
//! several runs, and the row labels of the laws and gain sets a comparison runs
//! ([`selection`]).
//!
//! Nothing here runs a simulation or writes a figure: the runners, the experiments, the
//! recorders and the figures all take their input from here.

pub mod cost;
pub mod kinematics;
pub mod metrics;
pub mod report;
pub mod selection;
pub mod timing;
pub mod trace;
