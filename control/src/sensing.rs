//! What the laws know of the sensors, and how they adapt to a sensor suite.
//!
//! Under perfect sensing (no suite: the paper's tasks) nothing here applies and every law runs
//! as it always did. Under a suite (the scenario's `[sensors]`, which the controller reads as
//! it reads the reference) every law:
//! * updates only on fresh samples: the observers predict through held samples and correct
//!   with gains for the whole interval ([`crate::Leso::update`]); the derivative filters of PID
//!   and CFLC hold their rate ([`crate::FilteredDerivative::hold`]);
//! * PID and CFLC take the error rate from the rate sensor when there is one, and from their
//!   derivative filter when there is none;
//! * the ADRC family bounds each observer's bandwidth by the sensor's noise and rate
//!   ([`bandwidth_bounds`]) and, where rates are measured, corrects the rate estimate with the
//!   rate sensor too ([`SensingPolicy::rate_aided`]). docs/results.md ("Sensing") compares
//!   these options; [`SensingPolicy::default`] is the one that measured best.

use crate::CHANNELS;

/// The sensors as the controller sees them, per channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorInfo {
    /// White noise on `q_i` (m, rad).
    pub noise_std: [f64; CHANNELS],
    /// Quantization step of `q_i` (m, rad; 0 = none); it counts as noise of `step / sqrt(12)`.
    pub quantization: [f64; CHANNELS],
    /// Time between new samples of `q_i`, s (the loop period for a sensor that measures
    /// every tick).
    pub sample_interval_s: [f64; CHANNELS],
    /// White noise on the measured rate `q'_i` (m/s, rad/s).
    pub rate_noise_std: [f64; CHANNELS],
    /// Whether rates are measured at all.
    pub rates_measured: bool,
}

/// How the laws adapt to a sensor suite; the options docs/results.md compares.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensingPolicy {
    /// Bound each ADRC observer's bandwidth by [`bandwidth_bounds`].
    pub bound_bandwidth: bool,
    /// Correct the ADRC observers' rate estimate with the rate sensor, where there is one.
    pub rate_aided: bool,
    /// The bound's noise criterion: the standard deviation of the force that measurement noise
    /// causes through the disturbance estimate (`z3 / b0`), as a fraction of the channel's
    /// output limit.
    pub force_noise_fraction: f64,
    /// The bound's rate criterion: the largest `w_o T`, `T` the sample interval (1: the error
    /// shrinks by `exp(-1)` per sample, well inside the sampling theorem's reach).
    pub max_pole_per_sample: f64,
}

impl Default for SensingPolicy {
    fn default() -> Self {
        Self {
            bound_bandwidth: true,
            rate_aided: true,
            force_noise_fraction: 0.05,
            max_pole_per_sample: 1.0,
        }
    }
}

impl SensingPolicy {
    /// Only the fresh-sample handling, no bound, no rate aiding: the reference the other
    /// options are measured against.
    pub fn fresh_only() -> Self {
        Self {
            bound_bandwidth: false,
            rate_aided: false,
            ..Self::default()
        }
    }
}

/// A sensor suite and the policy the laws follow under it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensing {
    pub info: SensorInfo,
    pub policy: SensingPolicy,
}

/// The largest observer bandwidth per channel (rad/s) that the sensor supports, for input gains
/// `b0` and output limits `limits` (N, N m): the smaller of
///
/// * the rate bound `max_pole_per_sample / T`, and
/// * the noise bound: white measurement noise `sigma` sampled every `T` passes into the
///   observer's disturbance estimate through `w^3 s^2 / (s + w)^3` (eq. 26-29 from `y` to
///   `z3`), whose noise gain gives `std(z3) = sigma sqrt(3 T / 16) w^(5/2)`. The force it causes,
///   `std(z3) / b0`, is held to `force_noise_fraction * limit`:
///   `w <= (fraction limit b0 / (sigma sqrt(3 T / 16)))^(2/5)`.
///
/// A channel without noise or quantization has the rate bound only.
pub fn bandwidth_bounds(
    info: &SensorInfo,
    policy: &SensingPolicy,
    b0: &[f64; CHANNELS],
    limits: &[f64; CHANNELS],
) -> [f64; CHANNELS] {
    std::array::from_fn(|i| {
        let t = info.sample_interval_s[i].max(f64::MIN_POSITIVE);
        let rate_bound = policy.max_pole_per_sample / t;
        let q = info.quantization[i];
        let sigma = (info.noise_std[i].powi(2) + q * q / 12.0).sqrt();
        if sigma <= 0.0 {
            return rate_bound;
        }
        let allowed_z3 = policy.force_noise_fraction * limits[i] * b0[i].abs();
        let noise_bound = (allowed_z3 / (sigma * (3.0 * t / 16.0).sqrt())).powf(0.4);
        rate_bound.min(noise_bound)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info() -> SensorInfo {
        SensorInfo {
            noise_std: [0.0; CHANNELS],
            quantization: [0.0; CHANNELS],
            sample_interval_s: [1e-3; CHANNELS],
            rate_noise_std: [0.0; CHANNELS],
            rates_measured: true,
        }
    }

    #[test]
    fn a_noiseless_sensor_is_bounded_by_its_rate_only() {
        let mut i = info();
        i.sample_interval_s[0] = 0.25;
        let w = bandwidth_bounds(&i, &SensingPolicy::default(), &[0.01; CHANNELS], &[1e3; 9]);
        assert_eq!(w[0], 4.0);
        assert_eq!(w[1], 1000.0);
    }

    #[test]
    fn more_noise_allows_less_bandwidth_by_the_two_fifths_power() {
        let mut i = info();
        i.noise_std[3] = 0.001;
        i.noise_std[4] = 0.032;
        let w = bandwidth_bounds(&i, &SensingPolicy::default(), &[0.2; CHANNELS], &[300.0; 9]);
        // 32 times the noise: 32^(2/5) = 4 times less bandwidth.
        assert!((w[3] / w[4] - 4.0).abs() < 1e-9, "{} {}", w[3], w[4]);
        // At the bound, the force noise is the allowed fraction of the limit.
        let sigma_z3 = 0.001 * (3.0 * 1e-3 / 16.0_f64).sqrt() * w[3].powf(2.5);
        assert!((sigma_z3 / 0.2 - 0.05 * 300.0).abs() < 1e-6);
    }
}
