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
//! * every observer (the ADRC family's, and the one PID and CFLC read through) corrects with
//!   the Kalman gains of its sensor's noise, rate, latency and a disturbance model
//!   ([`crate::kalman`], [`SensingPolicy::kalman`]), position and rate samples each weighed
//!   by their variance; the law's `w_o` stays a ceiling;
//! * the ADRC laws lower their closed-loop bandwidth per channel until the command steps the
//!   samples cause fit a command-variation budget ([`law_bandwidth_scale`],
//!   [`SensingPolicy::command_variation_budget_per_s`]);
//! * the earlier design, still selectable: each observer's bandwidth bounded by the sensor's
//!   noise and rate ([`bandwidth_bounds`]) and, where rates are measured, the rate estimate
//!   corrected with the rate sensor too ([`SensingPolicy::rate_aided`]).
//!
//! docs/results.md ("Sensing") compares these options; [`SensingPolicy::default`] is the one
//! that measured best on the shipped suites.

use crate::adrc::ObserverBank;
use crate::{Measurement, OutputLimits, CHANNELS};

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
    /// How old a sample of channel `i` is when it arrives, s.
    pub latency_s: [f64; CHANNELS],
}

impl SensorInfo {
    /// The variance of a position sample of channel `i` (m^2, rad^2): its white noise plus
    /// its quantization's `step^2 / 12`.
    pub fn position_var(&self, i: usize) -> f64 {
        let q = self.quantization[i];
        self.noise_std[i].powi(2) + q * q / 12.0
    }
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
    /// Where rates are measured and the observers are rate aided, the position correction is
    /// bounded too, so that the noise of `z1` through a law of this closed-loop bandwidth
    /// (rad/s; position gain `w_c^2 / b0`) stays within `force_noise_fraction` of the limit:
    /// the rate sensor then carries the motion and the disturbance, the position fixes only
    /// the drift. 0 turns this off.
    pub control_bandwidth_rad_s: f64,
    /// PID and CFLC read position and rate from an observer bank like the ADRC laws' (bounded
    /// and rate aided as they are; its `z3` unused) instead of the complementary
    /// [`PositionPrefilter`] and the rate sensor.
    pub observer_prefilter: bool,
    /// Correct the observers with Kalman gains ([`crate::kalman`]) from the sensors' noise and
    /// a disturbance model instead of bandwidth gains; the bandwidth bounds, the interval
    /// gains and the averaging start then do not apply (the covariance does their work).
    pub kalman: bool,
    /// The disturbance model of the Kalman gains: within this time (s) the disturbance can
    /// wander over the whole acceleration the actuator gives, `limit b0` (one standard
    /// deviation of its random walk). The default, 300 s (a tenth of the reach in 3 s), was
    /// chosen on the shipped suites from 1 to 1000 s (docs/results.md, "Sensing"): faster
    /// models follow the 4 Hz fixes' noise into the disturbance estimate and saturate x.
    pub disturbance_time_s: f64,
    /// The ADRC laws' closed-loop bandwidth is lowered, per channel, until the command steps
    /// its fresh samples cause vary the command by at most this much per second (in channel
    /// limits, expected value; [`law_bandwidth_scale`]). 0 turns it off. Kalman correction
    /// only (it needs the settled gains). The default, 1 limit per second, was chosen on the
    /// shipped suites against 0.5 (docs/results.md, "Sensing").
    pub command_variation_budget_per_s: f64,
}

impl Default for SensingPolicy {
    fn default() -> Self {
        Self {
            bound_bandwidth: true,
            rate_aided: true,
            force_noise_fraction: 0.05,
            max_pole_per_sample: 1.0,
            control_bandwidth_rad_s: 10.0,
            observer_prefilter: true,
            kalman: true,
            disturbance_time_s: 300.0,
            command_variation_budget_per_s: 1.0,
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
            observer_prefilter: false,
            kalman: false,
            ..Self::default()
        }
    }

    /// The bandwidth design (bounds, rate aiding, the averaging start) without the Kalman
    /// gains: the shipped policy before them.
    pub fn bandwidth_bounded() -> Self {
        Self {
            kalman: false,
            ..Self::default()
        }
    }

    /// Channel `i`'s noise model for the Kalman gains, for input gain `b0` and output limit
    /// `limit` (N, N m).
    pub fn channel_noise(
        &self,
        info: &SensorInfo,
        i: usize,
        b0: f64,
        limit: f64,
    ) -> crate::kalman::ChannelNoise {
        let scale = (limit * b0).abs();
        crate::kalman::ChannelNoise {
            position_var: info.position_var(i),
            rate_var: info.rates_measured.then(|| info.rate_noise_std[i].powi(2)),
            disturbance_psd: scale * scale / self.disturbance_time_s,
            disturbance_scale: scale,
            latency_s: info.latency_s[i],
        }
    }
}

/// A sensor suite and the policy the laws follow under it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensing {
    pub info: SensorInfo,
    pub policy: SensingPolicy,
}

/// The smallest [`law_bandwidth_scale`]: a law never slows below a twentieth of its tuned
/// bandwidth, whatever the sensors (the disturbance estimate's own steps may exceed any budget).
pub const MIN_LAW_BANDWIDTH_SCALE: f64 = 0.05;

/// The factor in `[MIN_LAW_BANDWIDTH_SCALE, 1]` on a law's closed-loop bandwidth that holds the
/// command variation its sensor's samples cause to `budget_per_s` (channel limits per second).
///
/// The law weighs the estimate by `g = [p, d, 1]` (`p` its gain on the position error, `d` on
/// the rate error, in `q''` per unit; SMADRC `k c`, `k + c`; LADRC `w_c^2`, `2 w_c`), and a
/// fresh sample steps the estimate by the settled Kalman gains
/// ([`crate::kalman::SampleSteps`]). Scaling the bandwidth by `a` (both poles) gives `g = [a^2 p, a d, 1]`; the force step is `g . dz / b0`,
/// and a step of standard deviation `sigma` every `T` varies the command by
/// `sqrt(2 / pi) sigma / T` per second. The largest `a` within the budget, by bisection.
pub fn law_bandwidth_scale(
    steps: &crate::kalman::SampleSteps,
    position_gain: f64,
    rate_gain: f64,
    b0: f64,
    sample_interval_s: f64,
    limit: f64,
    budget_per_s: f64,
) -> f64 {
    if budget_per_s <= 0.0 {
        return 1.0;
    }
    let variation = |a: f64| {
        command_variation_per_s(
            steps,
            &[a * a * position_gain, a * rate_gain, 1.0],
            b0,
            sample_interval_s,
            limit,
        )
    };
    if variation(1.0) <= budget_per_s {
        return 1.0;
    }
    let (mut low, mut high) = (MIN_LAW_BANDWIDTH_SCALE, 1.0);
    if variation(low) > budget_per_s {
        return low;
    }
    for _ in 0..50 {
        let mid = 0.5 * (low + high);
        if variation(mid) <= budget_per_s {
            low = mid;
        } else {
            high = mid;
        }
    }
    low
}

/// The expected command variation per second (channel limits) of a law weighing the estimate
/// by `g` (in `q''` per unit), input gain `b0`, whose estimate steps by `steps` every
/// `sample_interval_s`: `sqrt(2 / pi) std(g . dz) / (b0 T limit)`.
pub fn command_variation_per_s(
    steps: &crate::kalman::SampleSteps,
    g: &[f64; 3],
    b0: f64,
    sample_interval_s: f64,
    limit: f64,
) -> f64 {
    let sigma = steps.std_of(g) / b0.abs();
    (2.0 / std::f64::consts::PI).sqrt() * sigma / (sample_interval_s * limit)
}

/// Where the disturbance estimate's own steps exceed the command-variation budget, a law may
/// vary its command this many times as much as they do (the observer bank's
/// `law_bandwidth_scales`): chosen on the shipped suites against 3 (docs/results.md).
pub const LAW_SHARE_OVER_DISTURBANCE: f64 = 2.0;

/// The bandwidth PID's and CFLC's observer prefilter asks for, rad/s, before the sensors'
/// bounds: the top of the ADRC range, so that only the sensors limit it.
pub const PREFILTER_BANDWIDTH_RAD_S: f64 = 1000.0;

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
///
/// and, for rate-aided observers, the position bound of
/// [`SensingPolicy::control_bandwidth_rad_s`], with the law's position gain `position_gain`
/// (N/m, N m/rad; `w_c^2 / b0` when `None`).
pub fn bandwidth_bounds(
    info: &SensorInfo,
    policy: &SensingPolicy,
    b0: &[f64; CHANNELS],
    limits: &[f64; CHANNELS],
    position_gain: Option<&[f64; CHANNELS]>,
) -> [f64; CHANNELS] {
    std::array::from_fn(|i| {
        let t = info.sample_interval_s[i].max(f64::MIN_POSITIVE);
        let rate_bound = policy.max_pole_per_sample / t;
        let sigma = info.position_var(i).sqrt();
        if sigma <= 0.0 {
            return rate_bound;
        }
        let allowed_z3 = policy.force_noise_fraction * limits[i] * b0[i].abs();
        let noise_bound = (allowed_z3 / (sigma * (3.0 * t / 16.0).sqrt())).powf(0.4);
        let w_c = policy.control_bandwidth_rad_s;
        let gain = position_gain.map_or(w_c * w_c / b0[i].abs(), |g| g[i].abs());
        let position_bound = if policy.rate_aided && info.rates_measured && w_c > 0.0 && gain > 0.0
        {
            // z1's noise: sigma sqrt(l1 / (2 - l1)) per correction, l1 = 1 - beta^3; held to
            // fraction * limit / gain, i.e. l1 <= 2 r^2 / (1 + r^2).
            let r = policy.force_noise_fraction * limits[i] / (gain * sigma);
            let l1 = (2.0 * r * r / (1.0 + r * r)).min(1.0);
            if l1 >= 1.0 {
                f64::INFINITY
            } else {
                // beta^3 = 1 - l1  =>  w T = -ln(1 - l1) / 3.
                -(-l1).ln_1p() / (3.0 * t)
            }
        } else {
            f64::INFINITY
        };
        rate_bound.min(noise_bound).min(position_bound)
    })
}

/// The bandwidth of the rate sensor's correction per channel (rad/s, [`SensingPolicy::rate_aided`]):
/// the rate bound `max_pole_per_sample / T`, and the noise bound of the rate noise `sigma_v`
/// into `z3` through `w^2 s / (s + w)^2`, `std(z3) = sigma_v sqrt(T) w^(3/2) / 2`, held to the
/// same fraction of the limit: `w <= (2 fraction limit b0 / (sigma_v sqrt(T)))^(2/3)`.
pub fn rate_bandwidth_bounds(
    info: &SensorInfo,
    policy: &SensingPolicy,
    b0: &[f64; CHANNELS],
    limits: &[f64; CHANNELS],
) -> [f64; CHANNELS] {
    std::array::from_fn(|i| {
        let t = info.sample_interval_s[i].max(f64::MIN_POSITIVE);
        let rate_bound = policy.max_pole_per_sample / t;
        let sigma_v = info.rate_noise_std[i];
        if sigma_v <= 0.0 {
            return rate_bound;
        }
        let allowed_z3 = policy.force_noise_fraction * limits[i] * b0[i].abs();
        rate_bound.min((2.0 * allowed_z3 / (sigma_v * t.sqrt())).powf(2.0 / 3.0))
    })
}

/// The measurement prefilter of PID and CFLC under a sensor suite: per channel a
/// complementary filter that carries the position on the rate sensor between fixes (where rates
/// are measured) and moves towards each fresh fix by `kappa`:
///
/// ```text
/// every tick:   p += h y'_measured          (rates measured)
/// fresh fix:    p += kappa (y - p)
/// ```
///
/// A fix's noise reaches `p` with the standard deviation `sigma sqrt(kappa / (2 - kappa))`;
/// `kappa` is the largest that keeps it, times the law's position gain `kp` (N/m, N m/rad),
/// within `force_noise_fraction` of the limit: `kappa = min(1, 2 r^2 / (1 + r^2))`,
/// `r = fraction limit / (kp sigma)`. A noiseless sensor gets `kappa = 1` (the fix itself).
/// Without a suite the prefilter is off and the laws read `q` as it comes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionPrefilter {
    kappa: [f64; CHANNELS],
    estimate: [f64; CHANNELS],
    active: bool,
}

impl Default for PositionPrefilter {
    fn default() -> Self {
        Self::off()
    }
}

impl PositionPrefilter {
    /// No filtering: [`PositionPrefilter::step`] returns the measured `q`.
    pub fn off() -> Self {
        Self {
            kappa: [1.0; CHANNELS],
            estimate: [0.0; CHANNELS],
            active: false,
        }
    }

    /// The prefilter for `info`'s sensors ahead of a law of position gains `kp` (N/m, N m/rad)
    /// and output limits `limits`.
    pub fn new(
        info: &SensorInfo,
        policy: &SensingPolicy,
        kp: &[f64; CHANNELS],
        limits: &[f64; CHANNELS],
    ) -> Self {
        let kappa = std::array::from_fn(|i| {
            let sigma = info.position_var(i).sqrt();
            let gain = kp[i].abs();
            if sigma <= 0.0 || gain <= 0.0 {
                return 1.0;
            }
            let r = policy.force_noise_fraction * limits[i] / (gain * sigma);
            (2.0 * r * r / (1.0 + r * r)).min(1.0)
        });
        Self {
            kappa,
            estimate: [0.0; CHANNELS],
            active: true,
        }
    }

    /// The gain applied to each fresh fix.
    pub fn kappa(&self) -> [f64; CHANNELS] {
        self.kappa
    }

    /// Starts on the measured `q`.
    pub fn reset(&mut self, q: &[f64; CHANNELS]) {
        self.estimate = *q;
    }

    /// The filtered `q` after `measurement`, `elapsed_s` after the previous step.
    pub fn step(&mut self, measurement: &Measurement, elapsed_s: f64) -> [f64; CHANNELS] {
        if !self.active {
            return measurement.q;
        }
        for i in 0..CHANNELS {
            if measurement.rates_measured {
                self.estimate[i] += elapsed_s * measurement.qd[i];
            }
            if measurement.is_fresh(i) {
                self.estimate[i] += self.kappa[i] * (measurement.q[i] - self.estimate[i]);
            }
        }
        self.estimate
    }
}

/// What PID and CFLC read the position (and, from an observer, the rate) through under a
/// sensor suite: an observer bank ([`SensingPolicy::observer_prefilter`]) or the
/// complementary [`PositionPrefilter`]; without a suite the measured `q` as it comes. One
/// place for both baselines' set-up, restarts and step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct MeasurementFilter {
    prefilter: PositionPrefilter,
    observer: Option<ObserverBank>,
}

impl MeasurementFilter {
    /// No filtering (perfect sensing).
    pub fn off() -> Self {
        Self {
            prefilter: PositionPrefilter::off(),
            observer: None,
        }
    }

    /// The filter for `sensing` ahead of a law of position gains `kp` (N/m, N m/rad), input
    /// gains `b0`, sample period `h` (s) and output limits `limits`.
    pub fn new(
        sensing: &Sensing,
        b0: &[f64; CHANNELS],
        h: f64,
        limits: &OutputLimits,
        kp: &[f64; CHANNELS],
    ) -> Self {
        let observer = sensing.policy.observer_prefilter.then(|| {
            let mut bank = ObserverBank::new(&[PREFILTER_BANDWIDTH_RAD_S; CHANNELS], b0, h);
            bank.apply_sensing(sensing, limits, kp, false);
            bank
        });
        let limit_values = std::array::from_fn(|i| limits.get(i));
        Self {
            prefilter: PositionPrefilter::new(&sensing.info, &sensing.policy, kp, &limit_values),
            observer,
        }
    }

    /// Starts on `measurement` at a run's start, `u_prev` the force applied last.
    pub fn reset(&mut self, measurement: &Measurement, u_prev: &[f64; CHANNELS]) {
        self.prefilter.reset(&measurement.q);
        if let Some(bank) = &mut self.observer {
            bank.reset(measurement, u_prev);
        }
    }

    /// Re-seats on `measurement` after an outage or at a take-over, keeping what the observer
    /// learnt of the disturbance.
    pub fn resume(&mut self, measurement: &Measurement, u_applied: &[f64; CHANNELS]) {
        self.prefilter.reset(&measurement.q);
        if let Some(bank) = &mut self.observer {
            bank.resume(measurement, u_applied);
        }
    }

    /// The position the law reads after `measurement` (`elapsed_s` after the previous one),
    /// and the observer's rate estimate when there is an observer.
    pub fn step(
        &mut self,
        measurement: &Measurement,
        u_applied: &[f64; CHANNELS],
        elapsed_s: f64,
    ) -> ([f64; CHANNELS], Option<[f64; CHANNELS]>) {
        match &mut self.observer {
            Some(bank) => {
                let (z1, z2) = bank.observe(measurement, u_applied);
                (z1, Some(z2))
            }
            None => (self.prefilter.step(measurement, elapsed_s), None),
        }
    }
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
            latency_s: [0.0; CHANNELS],
        }
    }

    #[test]
    fn the_law_is_slowed_just_enough_to_keep_its_budget() {
        // Settled steps of a 4 Hz fix of 5 cm with a 5 mm/s rate sample, a stiff x loop.
        let noise = crate::kalman::ChannelNoise {
            position_var: 0.05 * 0.05,
            rate_var: Some(0.005 * 0.005),
            disturbance_psd: 0.04,
            disturbance_scale: 3.0,
            latency_s: 0.0,
        };
        let mut leso = crate::Leso::new(500.0, 0.01, 1e-3);
        leso.set_kalman(Some(noise));
        let steps = leso.settled_sample_steps(250).unwrap();
        let (p, d, b0, t, limit) = (400.0, 40.0, 0.01, 0.25, 1000.0);
        let variation =
            |a: f64| command_variation_per_s(&steps, &[a * a * p, a * d, 1.0], b0, t, limit);
        let full = variation(1.0);
        assert!(full > 0.5, "the stiff loop exceeds the budget: {full}");
        let a = law_bandwidth_scale(&steps, p, d, b0, t, limit, 0.5);
        assert!(a < 1.0 && a > MIN_LAW_BANDWIDTH_SCALE, "{a}");
        assert!((variation(a) - 0.5).abs() < 1e-6, "{}", variation(a));
        // A budget the loop already keeps leaves it as tuned; none at all too.
        assert_eq!(
            law_bandwidth_scale(&steps, p, d, b0, t, limit, 2.0 * full),
            1.0
        );
        assert_eq!(law_bandwidth_scale(&steps, p, d, b0, t, limit, 0.0), 1.0);
    }

    #[test]
    fn a_noiseless_sensor_is_bounded_by_its_rate_only() {
        let mut i = info();
        i.sample_interval_s[0] = 0.25;
        let w = bandwidth_bounds(
            &i,
            &SensingPolicy::default(),
            &[0.01; CHANNELS],
            &[1e3; 9],
            None,
        );
        assert_eq!(w[0], 4.0);
        assert_eq!(w[1], 1000.0);
    }

    #[test]
    fn more_noise_allows_less_bandwidth_by_the_two_fifths_power() {
        let mut i = info();
        i.noise_std[3] = 0.001;
        i.noise_std[4] = 0.032;
        let w = bandwidth_bounds(
            &i,
            &SensingPolicy::default(),
            &[0.2; CHANNELS],
            &[300.0; 9],
            None,
        );
        // 32 times the noise: 32^(2/5) = 4 times less bandwidth.
        assert!((w[3] / w[4] - 4.0).abs() < 1e-9, "{} {}", w[3], w[4]);
        // At the bound, the force noise is the allowed fraction of the limit.
        let sigma_z3 = 0.001 * (3.0 * 1e-3 / 16.0_f64).sqrt() * w[3].powf(2.5);
        assert!((sigma_z3 / 0.2 - 0.05 * 300.0).abs() < 1e-6);
    }
}
