//! The AUVMS's channels and their reference trajectories.
//!
//! * [`CHANNELS`] and [`ALL_FRESH`]: the nine channels `q = [x, y, z, phi, theta, psi, th1,
//!   th2, th3]` (earth-frame NED position in m, ZYX Euler angles in rad, joint angles in rad),
//!   and the mask with every one of them set.
//! * [`ChannelTrajectory`], [`Reference`]: what a scenario asks each channel to follow,
//!   evaluated analytically (no numerical differentiation, no allocation), so that the
//!   controllers get consistent `y_d`, `y_d'`, `y_d''` (paper eq. 32-33).
//!
//! Both live here, in the lowest crate with domain content, because every layer needs them
//! and none may reach the others: the wire contract (`ipc-types`) sizes its messages by
//! [`CHANNELS`], the nominal model (`auvms-model`) calls it `DOF`, the laws (`auvms-control`)
//! step on [`ReferenceSample`]s, the scenario files (`auvms-scenario`) hold
//! [`ChannelTrajectory`]s and the sensors (`auvms-sensors`) set [`ALL_FRESH`]. The crate needs
//! only `auvms-config` (for its errors) and serde, so none of them links IPC, linear algebra,
//! the physics or the laws through it; every other crate imports or re-exports these
//! definitions instead of repeating them.

use auvms_config::ConfigError;
use serde::{Deserialize, Serialize};

/// Number of channels: the vehicle's 6 degrees of freedom plus the arm's 3 joints, in the order
/// `q = [x, y, z, phi, theta, psi, th1, th2, th3]`.
pub const CHANNELS: usize = 9;

/// A per-channel bit mask with every channel set (bit `i` for channel `i`): every channel a
/// fresh sensor sample.
pub const ALL_FRESH: u32 = (1 << CHANNELS) - 1;

/// A reference trajectory for one channel. Each kind gives position, velocity and
/// acceleration analytically (no numerical differentiation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ChannelTrajectory {
    /// Hold `value` (m or rad).
    Constant { value: f64 },
    /// Pass through `values` at `times_s` with one cubic per segment that starts and ends at
    /// rest (zero velocity at every waypoint); hold the first value before the first time and
    /// the last value after the last time.
    Waypoints { times_s: Vec<f64>, values: Vec<f64> },
    /// `scale * A(t) * sin(P(t))` with the polynomials `A(t) = sum amplitude[i] t^i` and
    /// `P(t) = sum phase[i] t^i` (t in s). Task II's eq. (54) is this form, read in degrees,
    /// so its scale is pi/180.
    PolySin {
        amplitude: Vec<f64>,
        phase: Vec<f64>,
        scale: f64,
    },
}

impl ChannelTrajectory {
    /// Checks every value is finite and waypoint times increase; errors name `key`.
    pub fn validate(&self, key: &str) -> Result<(), ConfigError> {
        let finite = |k: &str, values: &[f64]| -> Result<(), ConfigError> {
            match values.iter().position(|v| !v.is_finite()) {
                Some(i) => Err(ConfigError::invalid(
                    format!("{key}.{k}[{i}]"),
                    values[i],
                    "allowed: a finite number",
                )),
                None => Ok(()),
            }
        };
        match self {
            Self::Constant { value } => finite("value", std::slice::from_ref(value)),
            Self::Waypoints { times_s, values } => {
                finite("times_s", times_s)?;
                finite("values", values)?;
                if times_s.is_empty() || times_s.len() != values.len() {
                    return Err(ConfigError::invalid(
                        format!("{key}.values"),
                        format!("{} values for {} times", values.len(), times_s.len()),
                        "allowed: one value per time, at least one",
                    ));
                }
                if let Some(i) = times_s.windows(2).position(|w| w[1] <= w[0]) {
                    return Err(ConfigError::invalid(
                        format!("{key}.times_s[{}]", i + 1),
                        times_s[i + 1],
                        format!("allowed: strictly increasing (after {})", times_s[i]),
                    ));
                }
                Ok(())
            }
            Self::PolySin {
                amplitude,
                phase,
                scale,
            } => {
                finite("amplitude", amplitude)?;
                finite("phase", phase)?;
                finite("scale", std::slice::from_ref(scale))
            }
        }
    }
}

/// The reference of all nine channels at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReferenceSample {
    /// `y_d` (m, rad).
    pub pos: [f64; CHANNELS],
    /// `y_d'` (m/s, rad/s).
    pub vel: [f64; CHANNELS],
    /// `y_d''` (m/s^2, rad/s^2).
    pub acc: [f64; CHANNELS],
}

/// Position, velocity and acceleration of one channel.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ChannelSample {
    pub pos: f64,
    pub vel: f64,
    pub acc: f64,
}

/// The nine channels' trajectories of a scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    channels: [ChannelTrajectory; CHANNELS],
}

impl Reference {
    pub fn new(channels: [ChannelTrajectory; CHANNELS]) -> Self {
        Self { channels }
    }

    /// The reference at run time `t_s`.
    pub fn sample(&self, t_s: f64) -> ReferenceSample {
        let mut out = ReferenceSample::default();
        for (i, trajectory) in self.channels.iter().enumerate() {
            let s = sample_channel(trajectory, t_s);
            out.pos[i] = s.pos;
            out.vel[i] = s.vel;
            out.acc[i] = s.acc;
        }
        out
    }
}

/// One channel's reference at `t_s`.
pub fn sample_channel(trajectory: &ChannelTrajectory, t_s: f64) -> ChannelSample {
    match trajectory {
        ChannelTrajectory::Constant { value } => ChannelSample {
            pos: *value,
            vel: 0.0,
            acc: 0.0,
        },
        ChannelTrajectory::Waypoints { times_s, values } => waypoints(times_s, values, t_s),
        ChannelTrajectory::PolySin {
            amplitude,
            phase,
            scale,
        } => poly_sin(amplitude, phase, *scale, t_s),
    }
}

/// Rest-to-rest cubic segments: on `[t0, t1]` with `s = (t - t0) / T`,
/// `p = p0 + (p1 - p0)(3 s^2 - 2 s^3)`, zero velocity at both ends.
fn waypoints(times_s: &[f64], values: &[f64], t_s: f64) -> ChannelSample {
    let hold = |value: f64| ChannelSample {
        pos: value,
        vel: 0.0,
        acc: 0.0,
    };
    let (Some(&first_t), Some(&last_t)) = (times_s.first(), times_s.last()) else {
        return ChannelSample::default();
    };
    if t_s <= first_t {
        return hold(values[0]);
    }
    if t_s >= last_t {
        return hold(values[values.len() - 1]);
    }
    // The segment with times_s[i] <= t < times_s[i + 1]; scenarios have a handful of waypoints.
    let i = times_s.partition_point(|&t| t <= t_s) - 1;
    let (t0, t1) = (times_s[i], times_s[i + 1]);
    let (p0, p1) = (values[i], values[i + 1]);
    let duration = t1 - t0;
    let s = (t_s - t0) / duration;
    let delta = p1 - p0;
    ChannelSample {
        pos: p0 + delta * (3.0 * s * s - 2.0 * s * s * s),
        vel: delta * (6.0 * s - 6.0 * s * s) / duration,
        acc: delta * (6.0 - 12.0 * s) / (duration * duration),
    }
}

/// `scale * A(t) sin(P(t))` and its first two derivatives.
fn poly_sin(amplitude: &[f64], phase: &[f64], scale: f64, t_s: f64) -> ChannelSample {
    let a = polynomial(amplitude, t_s);
    let p = polynomial(phase, t_s);
    let (sin_p, cos_p) = p[0].sin_cos();
    ChannelSample {
        pos: scale * a[0] * sin_p,
        vel: scale * (a[1] * sin_p + a[0] * cos_p * p[1]),
        acc: scale
            * (a[2] * sin_p
                + 2.0 * a[1] * cos_p * p[1]
                + a[0] * (cos_p * p[2] - sin_p * p[1] * p[1])),
    }
}

/// Value, first and second derivative of `sum c[i] t^i` (Horner).
fn polynomial(coefficients: &[f64], t: f64) -> [f64; 3] {
    let mut value = 0.0;
    let mut first = 0.0;
    let mut second = 0.0;
    for &c in coefficients.iter().rev() {
        second = second * t + 2.0 * first;
        first = first * t + value;
        value = value * t + c;
    }
    [value, first, second]
}

#[cfg(test)]
mod tests {
    use super::*;

    const H: f64 = 1e-5;

    fn check_derivatives(trajectory: &ChannelTrajectory, times: &[f64]) {
        for &t in times {
            let s = sample_channel(trajectory, t);
            let before = sample_channel(trajectory, t - H);
            let after = sample_channel(trajectory, t + H);
            let vel_fd = (after.pos - before.pos) / (2.0 * H);
            let acc_fd = (after.vel - before.vel) / (2.0 * H);
            assert!(
                (s.vel - vel_fd).abs() < 1e-5 * (1.0 + s.vel.abs()),
                "vel at {t}"
            );
            assert!(
                (s.acc - acc_fd).abs() < 1e-4 * (1.0 + s.acc.abs()),
                "acc at {t}"
            );
        }
    }

    #[test]
    fn waypoints_pass_through_their_points_at_rest() {
        let trajectory = ChannelTrajectory::Waypoints {
            times_s: vec![0.0, 5.0, 10.0],
            values: vec![1.0, 4.0, -2.0],
        };
        for (t, value) in [
            (0.0, 1.0),
            (5.0, 4.0),
            (10.0, -2.0),
            (20.0, -2.0),
            (-1.0, 1.0),
        ] {
            let s = sample_channel(&trajectory, t);
            assert!((s.pos - value).abs() < 1e-12, "pos at {t}");
            assert!(s.vel.abs() < 1e-12, "vel at {t}");
        }
        // Peak speed of a rest-to-rest cubic is 1.5 * distance / duration, at mid-segment.
        let mid = sample_channel(&trajectory, 2.5);
        assert!((mid.vel - 1.5 * 3.0 / 5.0).abs() < 1e-12);
        check_derivatives(&trajectory, &[0.7, 2.5, 4.9, 5.1, 8.3]);
    }

    #[test]
    fn poly_sin_derivatives_match_finite_differences() {
        let trajectory = ChannelTrajectory::PolySin {
            amplitude: vec![-2.21, -28.521, 2.862],
            phase: vec![3.024, -0.2132, -0.212, -0.035],
            scale: std::f64::consts::PI / 180.0,
        };
        check_derivatives(&trajectory, &[0.0, 0.5, 1.7, 3.3, 4.9]);
    }

    #[test]
    fn polynomial_gives_value_and_derivatives() {
        // 1 + 2t + 3t^2 at t = 2: 17, 14, 6.
        assert_eq!(polynomial(&[1.0, 2.0, 3.0], 2.0), [17.0, 14.0, 6.0]);
    }
}
