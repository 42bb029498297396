//! The PID baseline (paper eq. 55), per channel.

use crate::CHANNELS;

use super::config::{ControllerKind, PidGains};
use super::{
    check_inputs, check_result, ControlOutput, Controller, FilteredDerivative, Measurement,
    NonFiniteInput, OutputLimits,
};
use crate::reference::ReferenceSample;
use crate::sensing::MeasurementFilter;

/// `u = kp e + I + kd (y_d' - y'_f)` with `e = y_d - y`.
///
/// * Derivative on measurement: `y'_f` is the measured position differenced through a
///   first-order filter, so a jump in the reference never kicks the output; the reference
///   enters the derivative term only through its analytic velocity `y_d'`.
/// * The integral `I` is kept in force units (`I += ki h e`), so it can be set to the held
///   force for a bumpless start and a gain change does not jump the output.
/// * Anti-windup by clamping: `I` grows only until the output reaches its limit, and stays
///   within the limit itself, so it never holds the output in saturation once the error turns.
#[derive(Debug, Clone, PartialEq)]
pub struct Pid {
    gains: PidGains,
    h: f64,
    limits: OutputLimits,
    integral: [f64; CHANNELS],
    rate: [FilteredDerivative; CHANNELS],
    /// Take the error rate from the rate sensor instead of the derivative filter (under a
    /// sensor suite that measures rates, [`crate::sensing`]).
    measured_rates: bool,
    /// What the law reads the position through (off without a sensor suite).
    filter: MeasurementFilter,
}

impl Pid {
    pub fn new(gains: &PidGains, h: f64, limits: OutputLimits) -> Self {
        Self {
            gains: gains.clone(),
            h,
            limits,
            integral: [0.0; CHANNELS],
            rate: gains.derivative_filter_s.map(FilteredDerivative::new),
            measured_rates: false,
            filter: MeasurementFilter::off(),
        }
    }

    /// Adapts to a sensor suite: the rate sensor, where there is one, gives the error rate,
    /// and under the Kalman correction the loop is slowed per channel to the same command
    /// budget as the ADRC laws' (all three poles alike: `kp a^2`, `kd a`, `ki a^3`).
    pub fn apply_sensing(&mut self, sensing: &crate::sensing::Sensing, b0: &[f64; CHANNELS]) {
        self.measured_rates = sensing.info.rates_measured;
        self.filter = MeasurementFilter::new(sensing, b0, self.h, &self.limits, &self.gains.kp);
        let gains = std::array::from_fn(|i| (self.gains.kp[i], self.gains.kd[i]));
        let scale = self
            .filter
            .law_bandwidth_scales(sensing, &self.limits, &gains);
        for (i, a) in scale.into_iter().enumerate() {
            self.gains.kp[i] *= a * a;
            self.gains.kd[i] *= a;
            self.gains.ki[i] *= a * a * a;
        }
    }

    /// Channel `i`'s rate for this step: the derivative filter runs on fresh samples (and
    /// holds through held ones); the rate sensor's value replaces it where it is used.
    fn rate_of(
        &self,
        filter: &mut FilteredDerivative,
        measurement: &Measurement,
        value: f64,
        i: usize,
        elapsed_s: f64,
    ) -> f64 {
        let filtered = filter.step(value, elapsed_s, measurement.is_fresh(i));
        if self.measured_rates && measurement.rates_measured {
            measurement.qd[i]
        } else {
            filtered
        }
    }
}

impl Pid {
    /// Clamping anti-windup: the integral may move towards `candidate` only as far as it takes
    /// the output `pd + I` to its limit, never further, and never beyond the limit itself. It
    /// is not pulled back when the proportional and derivative terms alone saturate.
    fn clamped_integral(&self, i: usize, candidate: f64, current: f64, pd: f64) -> f64 {
        let limit = self.limits.get(i);
        let bounded = if candidate > current {
            current.max(candidate.min(limit - pd))
        } else {
            current.min(candidate.max(-limit - pd))
        };
        self.limits.clamp(i, bounded)
    }
}

impl Controller for Pid {
    fn name(&self) -> &'static str {
        ControllerKind::Pid.name()
    }

    /// The integral takes the held force and the derivative filter the measured rate, so a
    /// plant at rest on its reference sees the same force on the next tick.
    fn reset(&mut self, measurement: &Measurement, u_prev: &[f64; CHANNELS]) {
        for (i, &u) in u_prev.iter().enumerate() {
            self.integral[i] = self.limits.clamp(i, u);
            self.rate[i].reset(measurement.q[i], measurement.qd[i]);
        }
        self.filter.reset(measurement, u_prev);
    }

    /// The integral (the force that balanced the disturbance) is kept.
    fn resume(&mut self, measurement: &Measurement, u_applied: &[f64; CHANNELS]) {
        FilteredDerivative::reseat_all(&mut self.rate, measurement);
        self.filter.resume(measurement, u_applied);
    }

    /// The derivative filters are re-seated on the measurement and the integral set to what
    /// the next step's `pd` and its own increment `ki h e` leave of `u_target`.
    fn take_over(
        &mut self,
        measurement: &Measurement,
        reference: &ReferenceSample,
        u_applied: &[f64; CHANNELS],
        u_target: &[f64; CHANNELS],
    ) {
        FilteredDerivative::reseat_all(&mut self.rate, measurement);
        self.filter.resume(measurement, u_applied);
        let elapsed_s = measurement.elapsed_s(self.h);
        let g = &self.gains;
        for (i, &target) in u_target.iter().enumerate() {
            let e = reference.pos[i] - measurement.q[i];
            let y_dot = {
                let mut probe = self.rate[i];
                probe.update(measurement.q[i], elapsed_s)
            };
            let pd = g.kp[i] * e + g.kd[i] * (reference.vel[i] - y_dot);
            let integral = target - pd - g.ki[i] * elapsed_s * e;
            if integral.is_finite() {
                self.integral[i] = self.limits.clamp(i, integral);
            }
        }
    }

    fn step(
        &mut self,
        measurement: &Measurement,
        reference: &ReferenceSample,
        u_applied: &[f64; CHANNELS],
    ) -> Result<ControlOutput, NonFiniteInput> {
        check_inputs(measurement, reference, u_applied)?;
        let elapsed_s = measurement.elapsed_s(self.h);
        let g = &self.gains;
        let mut integral = self.integral;
        let mut rate = self.rate;
        let saved = self.filter.save();
        let (q, observed_rate) = self
            .filter
            .step(measurement, reference, u_applied, elapsed_s);
        let mut u = [0.0; CHANNELS];
        let mut rates = [0.0; CHANNELS];
        for i in 0..CHANNELS {
            let e = reference.pos[i] - q[i];
            let y_dot = match observed_rate {
                Some(z2) => {
                    rate[i].step(q[i], elapsed_s, measurement.is_fresh(i));
                    z2[i]
                }
                None => self.rate_of(&mut rate[i], measurement, q[i], i, elapsed_s),
            };
            rates[i] = y_dot;
            let pd = g.kp[i] * e + g.kd[i] * (reference.vel[i] - y_dot);
            // eq. (55), with clamping anti-windup on the integral.
            integral[i] =
                self.clamped_integral(i, integral[i] + g.ki[i] * elapsed_s * e, integral[i], pd);
            u[i] = self.limits.clamp(i, pd + integral[i]);
        }
        let checked = check_result("control output", &u)
            .and(check_result("PID integral", &integral))
            .and(check_result("PID rate estimate", &rates))
            .and(check_result("PID prefiltered position", &q));
        if let Err(refused) = checked {
            self.filter.restore(&saved);
            return Err(refused);
        }
        self.integral = integral;
        self.rate = rate;
        Ok(ControlOutput {
            u,
            diagnostics: Default::default(),
        })
    }
}
