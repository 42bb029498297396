//! Tracking, energy and observer metrics of one run, from its per-tick telemetry.
//!
//! Conventions (also in `docs/results.md`):
//! - Error vectors group channels: position (x, y, z), attitude (phi, theta, psi, wrapped),
//!   joints (th1..th3). `rms_*` is the root mean square over ticks of the error vector's
//!   Euclidean norm, `max_*` its largest value.
//! - The input is the command clamped to the scenario's actuator limits (what the plant applies).
//!   It is held over each tick (zero-order hold), so integrals over time are sums of
//!   `value(t_k) * (t_{k+1} - t_k)`.
//! - Every figure is computed on the plant's true state (`q_true`, `qd_true` of the telemetry),
//!   not on what the sensors measured; under perfect sensing the two are equal.
//! - `energy_j` is the integral of the mechanical power `sum_i |u_i q_i'|` (paper Figs. 9 and 14);
//!   `effort_n2s` is the integral of `|u|^2` (mixed units N^2 s and (N m)^2 s, as a plain sum).

use ipc_types::{Telemetry, CHANNELS};
use serde::{Deserialize, Serialize};

use crate::trace::{tracking_error, Trace};

/// Forward kinematics of the end effector: earth-frame position (m) from `q`.
pub type EndEffectorFn<'a> = &'a dyn Fn(&[f64; CHANNELS]) -> [f64; 3];

/// The tracking and energy figures of one run; field names are `report.json`'s.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Metrics {
    pub rms_pos_error_m: f64,
    pub max_pos_error_m: f64,
    pub rms_att_error_rad: f64,
    pub rms_joint_error_rad: f64,
    pub max_joint_error_rad: f64,
    pub rms_ee_error_m: f64,
    pub energy_j: f64,
    pub effort_n2s: f64,
    /// Fraction of ticks on which at least one channel's command reached its limit.
    pub saturated_fraction: f64,
    /// Per channel, rms of `z3 - xi` (observer estimate minus true total disturbance, m/s^2 or
    /// rad/s^2). For controllers without an observer `z3 = 0`, so this is the rms of `xi` itself.
    pub rms_disturbance_error: [f64; CHANNELS],
}

/// Running sums of square and maximum of one error norm.
#[derive(Default)]
struct NormStats {
    sum_sq: f64,
    max: f64,
}

impl NormStats {
    fn add(&mut self, norm: f64) {
        self.sum_sq += norm * norm;
        self.max = self.max.max(norm);
    }

    fn rms(&self, n: usize) -> f64 {
        (self.sum_sq / n as f64).sqrt()
    }
}

/// The command of `tick` as the plant applies it: clamped to `limits`.
pub fn applied_input(tick: &Telemetry, limits: &[f64; CHANNELS]) -> [f64; CHANNELS] {
    std::array::from_fn(|i| tick.u[i].clamp(-limits[i], limits[i]))
}

/// Mechanical power `sum_i |u_i q_i'|` of one tick, W.
pub fn mechanical_power_w(u: &[f64; CHANNELS], qd: &[f64; CHANNELS]) -> f64 {
    u.iter().zip(qd).map(|(u, v)| (u * v).abs()).sum()
}

/// Hold time of each tick, s: the gap to the next tick; the last tick repeats the previous gap.
fn hold_times_s(ticks: &[Telemetry]) -> Vec<f64> {
    let mut holds: Vec<f64> = ticks
        .windows(2)
        .map(|w| (w[1].sim_time_ns.saturating_sub(w[0].sim_time_ns)) as f64 * 1e-9)
        .collect();
    if let Some(&last) = holds.last() {
        holds.push(last);
    } else if !ticks.is_empty() {
        holds.push(0.0);
    }
    holds
}

/// Cumulative energy after each tick, J (for the energy figures).
pub fn cumulative_energy_j(trace: &Trace, limits: &[f64; CHANNELS]) -> Vec<f64> {
    let mut energy = 0.0;
    trace
        .ticks
        .iter()
        .zip(hold_times_s(&trace.ticks))
        .map(|(tick, h)| {
            energy += mechanical_power_w(&applied_input(tick, limits), &tick.qd_true) * h;
            energy
        })
        .collect()
}

fn norm<const N: usize>(tick: &Telemetry, channels: [usize; N]) -> f64 {
    channels
        .iter()
        .map(|&i| tracking_error(tick, i).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// End-effector position error of one tick, m: forward kinematics of the true `q` minus that of
/// the reference.
pub fn end_effector_error(tick: &Telemetry, fk: EndEffectorFn) -> [f64; 3] {
    let actual = fk(&tick.q_true);
    let wanted = fk(&tick.reference_pos);
    std::array::from_fn(|i| actual[i] - wanted[i])
}

/// All metrics of one run. An empty trace gives zeros.
pub fn compute(trace: &Trace, limits: &[f64; CHANNELS], fk: EndEffectorFn) -> Metrics {
    let ticks = &trace.ticks;
    let n = ticks.len().max(1);
    let (mut pos, mut att, mut joint, mut ee) = (
        NormStats::default(),
        NormStats::default(),
        NormStats::default(),
        NormStats::default(),
    );
    let mut energy_j = 0.0;
    let mut effort_n2s = 0.0;
    let mut saturated = 0usize;
    let mut disturbance_sq = [0.0; CHANNELS];
    for (tick, h) in ticks.iter().zip(hold_times_s(ticks)) {
        pos.add(norm(tick, [0, 1, 2]));
        att.add(norm(tick, [3, 4, 5]));
        joint.add(norm(tick, [6, 7, 8]));
        let e = end_effector_error(tick, fk);
        ee.add((e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt());

        let u = applied_input(tick, limits);
        energy_j += mechanical_power_w(&u, &tick.qd_true) * h;
        effort_n2s += u.iter().map(|v| v * v).sum::<f64>() * h;
        if (0..CHANNELS).any(|i| tick.u[i].abs() >= limits[i]) {
            saturated += 1;
        }
        for (i, sq) in disturbance_sq.iter_mut().enumerate() {
            *sq += (tick.z3[i] - tick.disturbance_true[i]).powi(2);
        }
    }
    Metrics {
        rms_pos_error_m: pos.rms(n),
        max_pos_error_m: pos.max,
        rms_att_error_rad: att.rms(n),
        rms_joint_error_rad: joint.rms(n),
        max_joint_error_rad: joint.max,
        rms_ee_error_m: ee.rms(n),
        energy_j,
        effort_n2s,
        saturated_fraction: saturated as f64 / n as f64,
        rms_disturbance_error: disturbance_sq.map(|s| (s / n as f64).sqrt()),
    }
}

/// Per-channel rms tracking error over a run (m or rad; angles wrapped).
pub fn rms_channel_errors(trace: &Trace) -> [f64; CHANNELS] {
    let n = trace.ticks.len().max(1) as f64;
    std::array::from_fn(|i| {
        (trace
            .ticks
            .iter()
            .map(|t| tracking_error(t, i).powi(2))
            .sum::<f64>()
            / n)
            .sqrt()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const TICK_NS: u64 = 1_000_000;
    const LIMITS: [f64; CHANNELS] = [1000.0; CHANNELS];

    fn trace_of(n: usize, fill: impl Fn(usize, &mut Telemetry)) -> Trace {
        let ticks = (0..n)
            .map(|k| {
                let mut t = crate::trace::blank_telemetry();
                t.sim_time_ns = k as u64 * TICK_NS;
                fill(k, &mut t);
                t
            })
            .collect();
        Trace::new("test", ticks)
    }

    fn origin(_: &[f64; CHANNELS]) -> [f64; 3] {
        [0.0; 3]
    }

    #[test]
    fn energy_of_a_force_against_a_sinusoidal_rate_is_four_amplitudes_per_period() {
        // u = F, q' = V sin(w t) over one period 2 pi / w: integral of |F V sin| = 4 F V / w.
        const FORCE_N: f64 = 50.0;
        const SPEED_M_S: f64 = 0.8;
        const OMEGA: f64 = std::f64::consts::PI; // period 2 s
        let n = 2000;
        let trace = trace_of(n, |k, t| {
            t.u[0] = FORCE_N;
            t.qd_true[0] = SPEED_M_S * (OMEGA * k as f64 * 1e-3).sin();
        });
        let expected = 4.0 * FORCE_N * SPEED_M_S / OMEGA;
        let metrics = compute(&trace, &LIMITS, &origin);
        assert!(
            (metrics.energy_j - expected).abs() < 1e-3 * expected,
            "energy {} J, expected {expected} J",
            metrics.energy_j
        );
    }

    #[test]
    fn effort_of_a_constant_force_is_its_square_times_duration() {
        let trace = trace_of(1001, |_, t| t.u[2] = 10.0);
        let metrics = compute(&trace, &LIMITS, &origin);
        // 1001 ticks held 1 ms each.
        assert!((metrics.effort_n2s - 100.0 * 1.001).abs() < 1e-9);
    }

    #[test]
    fn energy_counts_only_the_applied_saturated_input() {
        let limits = [10.0; CHANNELS];
        let trace = trace_of(1000, |_, t| {
            t.u[0] = 40.0;
            t.qd_true[0] = 1.0;
        });
        let metrics = compute(&trace, &limits, &origin);
        assert!((metrics.energy_j - 10.0).abs() < 1e-9);
        assert_eq!(metrics.saturated_fraction, 1.0);
    }

    #[test]
    fn errors_and_energy_are_those_of_the_true_state_not_of_the_measurement() {
        let trace = trace_of(100, |_, t| {
            // The sensors saw an error and a motion that the plant did not have.
            t.q[0] = 0.5;
            t.qd[0] = 2.0;
            t.u[0] = 10.0;
        });
        let metrics = compute(&trace, &LIMITS, &origin);
        assert_eq!(metrics.rms_pos_error_m, 0.0);
        assert_eq!(metrics.energy_j, 0.0);
    }

    #[test]
    fn position_error_is_the_norm_over_the_three_axes() {
        let trace = trace_of(10, |_, t| {
            t.q_true[0] = 3.0;
            t.q_true[1] = 4.0;
        });
        let metrics = compute(&trace, &LIMITS, &origin);
        assert!((metrics.rms_pos_error_m - 5.0).abs() < 1e-12);
        assert!((metrics.max_pos_error_m - 5.0).abs() < 1e-12);
        assert_eq!(metrics.rms_joint_error_rad, 0.0);
    }
}
