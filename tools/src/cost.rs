//! The one tuning cost used for every controller (`auvms tune`), so that the baselines' gains
//! are as well tuned as FSMADRC's, by the same measure.
//!
//! `J = (1/9) sum_i rms(e_i) / s_i + ENERGY_WEIGHT * (energy_j / duration_s) / POWER_SCALE_W`
//!
//! - `rms(e_i)`: rms tracking error of channel i over the run.
//! - `s_i`: the error that counts as "one unit" on that channel: 0.05 m for position, 0.02 rad
//!   (1.15 degrees) for attitude and joints. Normalising puts metres and radians on one scale
//!   so no channel dominates by its unit.
//! - The energy term, mean mechanical power over `POWER_SCALE_W`, weighted by `ENERGY_WEIGHT`,
//!   only breaks ties between gains that track alike, in favour of the thriftier one.
//! - A run whose state or command goes non-finite, in which the controller went SAFE (it
//!   refuses a non-finite or implausible state, so the recorded state stops there), or whose
//!   tracking error explodes, costs `DIVERGED` so the optimiser steps back.

use ipc_types::CHANNELS;

use crate::metrics::{cumulative_energy_j, rms_channel_errors};
use crate::trace::Trace;

/// Error scale per channel: m for x, y, z; rad for the angles and joints.
pub const ERROR_SCALE: [f64; CHANNELS] = [0.05, 0.05, 0.05, 0.02, 0.02, 0.02, 0.02, 0.02, 0.02];
/// Weight of the energy term.
pub const ENERGY_WEIGHT: f64 = 0.05;
/// Mean mechanical power that counts as one unit, W.
pub const POWER_SCALE_W: f64 = 100.0;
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
    let errors = rms_channel_errors(trace);
    let tracking = errors
        .iter()
        .zip(ERROR_SCALE)
        .map(|(e, s)| e / s)
        .sum::<f64>()
        / CHANNELS as f64;
    let energy_j = cumulative_energy_j(trace, limits)
        .last()
        .copied()
        .unwrap_or(0.0);
    let cost = tracking + ENERGY_WEIGHT * energy_j / duration_s.max(1e-9) / POWER_SCALE_W;
    if cost.is_finite() {
        cost.min(DIVERGED)
    } else {
        DIVERGED
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trace::blank_telemetry;

    fn run(offset: [f64; CHANNELS]) -> Trace {
        let ticks = (0..100)
            .map(|k| {
                let mut t = blank_telemetry();
                t.sim_time_ns = k * 1_000_000;
                t.q = offset;
                t.q_true = offset;
                t
            })
            .collect();
        Trace::new("test", ticks)
    }

    #[test]
    fn one_scale_unit_of_error_on_every_channel_costs_one() {
        let cost = tuning_cost(&run(ERROR_SCALE), &[100.0; CHANNELS], 0.1);
        assert!((cost - 1.0).abs() < 1e-12, "{cost}");
    }

    #[test]
    fn a_non_finite_state_costs_the_divergence_penalty() {
        let mut offset = [0.0; CHANNELS];
        offset[4] = f64::NAN;
        assert_eq!(tuning_cost(&run(offset), &[100.0; CHANNELS], 0.1), DIVERGED);
    }
}
