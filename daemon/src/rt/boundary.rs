//! The loop's two boundaries: a state is checked before the law sees it, and a command is
//! checked right before it is published. Non-finite or implausible data never crosses either.

use auvms_config::{check_range, ConfigError};
use ipc_types::{HeaderError, PlantState, CHANNELS};
use serde::{Deserialize, Serialize};

/// Plausible magnitudes of a measured state; a state beyond them is refused as corrupt.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StateBounds {
    /// `|q_i|` per channel: m for x, y, z; rad for the Euler angles and the joints.
    pub max_abs_q: [f64; CHANNELS],
    /// `|q'_i|` per channel: m/s, rad/s.
    pub max_abs_qd: [f64; CHANNELS],
}

impl Default for StateBounds {
    fn default() -> Self {
        Self {
            max_abs_q: [
                1000.0, 1000.0, 1000.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0,
            ],
            max_abs_qd: [20.0, 20.0, 20.0, 50.0, 50.0, 50.0, 50.0, 50.0, 50.0],
        }
    }
}

impl StateBounds {
    /// Every bound finite and positive; the error names `table.key[i]`.
    pub fn validate(&self, table: &str) -> Result<(), ConfigError> {
        for (key, values) in [
            ("max_abs_q", &self.max_abs_q),
            ("max_abs_qd", &self.max_abs_qd),
        ] {
            for (i, &v) in values.iter().enumerate() {
                check_range(&format!("{table}.{key}[{i}]"), v, f64::MIN_POSITIVE, 1e9)?;
            }
        }
        Ok(())
    }
}

/// Why a received state was refused.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum StateRejection {
    #[error(transparent)]
    Header(#[from] HeaderError),
    #[error("run id 0 (no plant publishes it)")]
    NoRunId,
    #[error("a state of run {received} while run {serving} is live (a second plant?)")]
    OtherRun { serving: u64, received: u64 },
    #[error("sequence number went backwards within run {run_id}: {received} after {last}")]
    SeqBackwards {
        run_id: u64,
        last: u64,
        received: u64,
    },
    #[error("{field}[{channel}] is not finite")]
    NonFinite { field: &'static str, channel: usize },
    #[error("{field}[{channel}] = {value} is beyond the bound {bound}")]
    OutOfBounds {
        field: &'static str,
        channel: usize,
        value: f64,
        bound: f64,
    },
    #[error(
        "state {seq} is at simulated time {sim_time_ns} ns, not {expected_ns} ns: the plant \
         does not run at this controller's period of {period_ns} ns (rate_hz)"
    )]
    OffPeriod {
        seq: u64,
        sim_time_ns: u64,
        expected_ns: u64,
        period_ns: u64,
    },
}

/// What a state must satisfy besides its header and sequence: plausible values, and a
/// simulated time on the controller's period grid.
#[derive(Debug, Clone, PartialEq)]
pub struct StateChecks {
    pub bounds: StateBounds,
    /// The controller's period, ns.
    pub period_ns: u64,
}

/// How far a state's simulated time may lie off `seq * period`, ns: the plant rounds its
/// time to whole nanoseconds, and any real mismatch of periods grows past this within a few
/// states.
const PERIOD_GRID_TOLERANCE_NS: u64 = 1_000;

fn all_finite(field: &'static str, values: &[f64; CHANNELS]) -> Result<(), StateRejection> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(channel) => Err(StateRejection::NonFinite { field, channel }),
        None => Ok(()),
    }
}

fn within(
    field: &'static str,
    values: &[f64; CHANNELS],
    bounds: &[f64; CHANNELS],
) -> Result<(), StateRejection> {
    for (channel, (&value, &bound)) in values.iter().zip(bounds).enumerate() {
        if value.abs() > bound {
            return Err(StateRejection::OutOfBounds {
                field,
                channel,
                value,
                bound,
            });
        }
    }
    Ok(())
}

/// Checks the values the law reads (`q`, `q'`, and `u_applied` for its observer): finite, and
/// `q`, `q'` within the bounds; and that state k is at simulated time `k * period`. A plant on
/// another period (another model file, another `rate_hz`) would otherwise be controlled with
/// observer and gains discretised for the wrong step, silently. The header and sequence are
/// checked by the loop, which knows the run it serves.
pub fn check_state_values(state: &PlantState, checks: &StateChecks) -> Result<(), StateRejection> {
    all_finite("q", &state.q)?;
    all_finite("qd", &state.qd)?;
    all_finite("u_applied", &state.u_applied)?;
    within("q", &state.q, &checks.bounds.max_abs_q)?;
    within("qd", &state.qd, &checks.bounds.max_abs_qd)?;
    let seq = state.header.seq;
    let expected_ns = seq.saturating_mul(checks.period_ns);
    if state.sim_time_ns.abs_diff(expected_ns) > PERIOD_GRID_TOLERANCE_NS {
        return Err(StateRejection::OffPeriod {
            seq,
            sim_time_ns: state.sim_time_ns,
            expected_ns,
            period_ns: checks.period_ns,
        });
    }
    Ok(())
}

/// What the last check did to a command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommandCheck {
    /// Finite and within the limits: published as computed.
    Passed,
    /// Some channel beyond its actuator limit was clamped onto it.
    Clamped,
    /// A channel was not finite: the whole command is zeroed and published as SAFE.
    NonFinite,
}

/// The last check before a command is published: never a non-finite value, never beyond the
/// actuator limits, whatever the law computed from whatever the plant sent.
pub fn guard_command(u: &mut [f64; CHANNELS], limits: &[f64; CHANNELS]) -> CommandCheck {
    if u.iter().any(|v| !v.is_finite()) {
        *u = [0.0; CHANNELS];
        return CommandCheck::NonFinite;
    }
    let mut check = CommandCheck::Passed;
    for (value, &limit) in u.iter_mut().zip(limits) {
        if value.abs() > limit {
            *value = value.clamp(-limit, limit);
            check = CommandCheck::Clamped;
        }
    }
    check
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIMIT_N: f64 = 100.0;
    const PERIOD_NS: u64 = 1_000_000;
    const SEQ: u64 = 40;

    fn checks() -> StateChecks {
        StateChecks {
            bounds: StateBounds::default(),
            period_ns: PERIOD_NS,
        }
    }

    fn state() -> PlantState {
        PlantState::at_rest(7, SEQ, PERIOD_NS, 0)
    }

    #[test]
    fn a_nan_in_the_rates_is_refused_naming_its_channel() {
        let mut s = state();
        s.qd[4] = f64::NAN;
        assert_eq!(
            check_state_values(&s, &checks()),
            Err(StateRejection::NonFinite {
                field: "qd",
                channel: 4
            })
        );
    }

    #[test]
    fn an_infinite_applied_force_is_refused() {
        let mut s = state();
        s.u_applied[0] = f64::INFINITY;
        assert!(check_state_values(&s, &checks()).is_err());
    }

    #[test]
    fn a_position_beyond_its_bound_is_refused() {
        let mut s = state();
        s.q[2] = 1e4;
        assert!(matches!(
            check_state_values(&s, &checks()),
            Err(StateRejection::OutOfBounds { channel: 2, .. })
        ));
    }

    #[test]
    fn a_plausible_state_passes() {
        assert_eq!(check_state_values(&state(), &checks()), Ok(()));
    }

    #[test]
    fn a_plant_on_another_period_is_refused_with_both_times_named() {
        let mut s = state();
        s.sim_time_ns = SEQ * 2 * PERIOD_NS;
        let refused = check_state_values(&s, &checks()).unwrap_err();
        assert_eq!(
            refused,
            StateRejection::OffPeriod {
                seq: SEQ,
                sim_time_ns: SEQ * 2 * PERIOD_NS,
                expected_ns: SEQ * PERIOD_NS,
                period_ns: PERIOD_NS,
            }
        );
        assert!(refused.to_string().contains("80000000 ns, not 40000000 ns"));
    }

    #[test]
    fn a_simulated_time_rounded_to_the_nanosecond_passes() {
        let mut s = state();
        s.sim_time_ns += 1;
        assert_eq!(check_state_values(&s, &checks()), Ok(()));
    }

    #[test]
    fn a_non_finite_command_is_zeroed() {
        let mut u = [1.0; CHANNELS];
        u[3] = f64::NAN;
        assert_eq!(
            guard_command(&mut u, &[LIMIT_N; CHANNELS]),
            CommandCheck::NonFinite
        );
        assert_eq!(u, [0.0; CHANNELS]);
    }

    #[test]
    fn a_command_beyond_the_actuator_limit_is_clamped_onto_it() {
        let mut u = [0.0; CHANNELS];
        u[0] = -3.0 * LIMIT_N;
        assert_eq!(
            guard_command(&mut u, &[LIMIT_N; CHANNELS]),
            CommandCheck::Clamped
        );
        assert_eq!(u[0], -LIMIT_N);
    }

    #[test]
    fn a_zero_bound_is_refused_naming_its_key() {
        let mut bounds = StateBounds::default();
        bounds.max_abs_qd[1] = 0.0;
        let error = bounds.validate("state_bounds").unwrap_err().to_string();
        assert!(error.contains("state_bounds.max_abs_qd[1]"), "{error}");
    }
}
