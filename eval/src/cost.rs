//! The one tuning cost used for every controller (`auvms tune`), so that the baselines' gains
//! are as well tuned as FSMADRC's, by the same measure.
//!
//! `J = (1/9) sum_i rms(e_i) / s_i + ENERGY_WEIGHT * (energy_j / duration_s) / POWER_SCALE_W
//!      + VARIATION_WEIGHT * (command_variation / duration_s) / VARIATION_SCALE_PER_S`
//!
//! - `rms(e_i)`: rms tracking error of channel i over the run.
//! - `s_i` ([`ERROR_SCALE`]): the error that counts as "one unit" on that channel: 0.05 m
//!   for position, 0.02 rad (1.15 degrees) for attitude and joints. Normalising puts metres
//!   and radians on one scale so no channel dominates by its unit.
//! - The energy term, mean mechanical power over `POWER_SCALE_W`, weighted by `ENERGY_WEIGHT`,
//!   only breaks ties between gains that track alike, in favour of the thriftier one.
//! - The variation term, the command's total variation per second in channel limits
//!   ([`crate::metrics::command_variation`]), makes chattering lose: a smooth run of the
//!   shipped laws varies by well under one limit per second and pays next to nothing, while one
//!   channel switching between its limits every tick varies by 2000 limits per second and pays
//!   `VARIATION_WEIGHT * 2000 / VARIATION_SCALE_PER_S` = 10, ten times the error of a whole
//!   scale unit on every channel. Without it the optimiser drove the ADRC laws' gains to
//!   extremes that tracked a little closer by chattering (docs/results.md).
//! - A run whose state or command goes non-finite, in which the controller went SAFE (it
//!   refuses a non-finite or implausible state, so the recorded state stops there), or whose
//!   tracking error explodes, costs `DIVERGED` so the optimiser steps back.

use ipc_types::CHANNELS;

use crate::metrics::{command_variation, cumulative_energy_j, rms_channel_errors};
pub use crate::metrics::{tracking_part, ERROR_SCALE};
use crate::trace::Trace;
/// Weight of the energy term.
pub const ENERGY_WEIGHT: f64 = 0.05;
/// Mean mechanical power that counts as one unit, W.
pub const POWER_SCALE_W: f64 = 100.0;
/// Weight of the command-variation term.
pub const VARIATION_WEIGHT: f64 = 0.05;
/// Command variation per second that counts as one unit, channel limits per second.
pub const VARIATION_SCALE_PER_S: f64 = 10.0;
/// Cost of a diverged run.
pub const DIVERGED: f64 = 1e6;

/// The tuning cost of a run (lower is better); `duration_s` is the scenario's length.
pub fn tuning_cost(trace: &Trace, limits: &[f64; CHANNELS], duration_s: f64) -> f64 {
    let finite = trace
        .ticks
        .iter()
        .all(|t| t.q.iter().chain(&t.u).all(|v| v.is_finite()));
    if !finite || trace.ticks.is_empty() || trace.went_safe() {
        return DIVERGED;
    }
    let tracking = tracking_part(&rms_channel_errors(trace));
    let energy_j = cumulative_energy_j(trace, limits)
        .last()
        .copied()
        .unwrap_or(0.0);
    let duration_s = duration_s.max(1e-9);
    let cost = tracking
        + ENERGY_WEIGHT * energy_j / duration_s / POWER_SCALE_W
        + VARIATION_WEIGHT * command_variation(trace, limits) / duration_s / VARIATION_SCALE_PER_S;
    if cost.is_finite() {
        cost.min(DIVERGED)
    } else {
        DIVERGED
    }
}
