//! The PID baseline (paper eq. 55), per channel.

use crate::CHANNELS;

use super::config::{ControllerKind, PidGains};
use super::{
    check_inputs, check_result, ControlOutput, Controller, FilteredDerivative, Measurement,
    NonFiniteInput, OutputLimits,
};
use crate::prefilter::{self, Prefilter};
use crate::reference::ReferenceSample;
use crate::sensing::BaselineSuite;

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
    /// Under a sensor suite, what the law reads position and rate through (without one, the
    /// measured position and the derivative filter).
    filter: Option<Prefilter>,
}

impl Pid {
    pub fn new(gains: &PidGains, h: f64, limits: OutputLimits) -> Self {
        Self {
            gains: gains.clone(),
            h,
            limits,
            integral: [0.0; CHANNELS],
            rate: gains.derivative_filter_s.map(FilteredDerivative::new),
            filter: None,
        }
    }

    /// The law under a sensor suite, from its design ([`crate::sensing::baseline_suite`],
    /// sized at `(kp, kd)`): position and rate read through the suite's filter, the loop
    /// slowed by its bandwidth factors (all three poles alike: `kp a^2`, `kd a`, `ki a^3`).
    pub(crate) fn with_suite(
        gains: &PidGains,
        suite: &BaselineSuite,
        h: f64,
        limits: OutputLimits,
    ) -> Self {
        let mut gains = gains.clone();
        for (i, &a) in suite.bandwidth_scale.iter().enumerate() {
            gains.kp[i] *= a * a;
            gains.kd[i] *= a;
            gains.ki[i] *= a * a * a;
        }
        Self {
            filter: Some(suite.filter),
            ..Self::new(&gains, h, limits)
        }
    }

    /// The law's force gains `(kp, kd)` on the position and rate errors, per channel.
    pub(crate) fn loop_gains(gains: &PidGains) -> [(f64, f64); CHANNELS] {
        std::array::from_fn(|i| (gains.kp[i], gains.kd[i]))
    }
}

/// Clamping anti-windup: the integral may move from `current` towards `candidate` only as far
/// as it takes the output `pd + I` to its `limit` (positive), never further, and never beyond
/// the limit itself. It is not pulled back when the proportional and derivative terms alone
/// saturate.
pub(crate) fn clamped_integral(limit: f64, candidate: f64, current: f64, pd: f64) -> f64 {
    let bounded = if candidate > current {
        current.max(candidate.min(limit - pd))
    } else {
        current.min(candidate.max(-limit - pd))
    };
    bounded.clamp(-limit, limit)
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
        if let Some(filter) = &mut self.filter {
            filter.reset(measurement, u_prev);
        }
    }

    /// The integral (the force that balanced the disturbance) is kept.
    fn resume(&mut self, measurement: &Measurement, u_applied: &[f64; CHANNELS]) {
        prefilter::resume(&mut self.rate, &mut self.filter, measurement, u_applied);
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
        prefilter::resume(&mut self.rate, &mut self.filter, measurement, u_applied);
        let elapsed_s = measurement.elapsed_s(self.h);
        let g = &self.gains;
        for (i, &target) in u_target.iter().enumerate() {
            let e = reference.pos[i] - measurement.q[i];
            let y_dot = self.rate[i].peek(measurement.q[i], elapsed_s);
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
        let saved = self.filter;
        let (q, observed_rate) =
            prefilter::read(&mut self.filter, measurement, reference, u_applied);
        let mut u = [0.0; CHANNELS];
        let mut rates = [0.0; CHANNELS];
        for i in 0..CHANNELS {
            let e = reference.pos[i] - q[i];
            // The derivative filter runs on fresh samples and holds through held ones; under a
            // suite the filter's rate estimate replaces it.
            let filtered = rate[i].step(q[i], elapsed_s, measurement.is_fresh(i));
            let y_dot = observed_rate.map_or(filtered, |z2| z2[i]);
            rates[i] = y_dot;
            let pd = g.kp[i] * e + g.kd[i] * (reference.vel[i] - y_dot);
            // eq. (55), with clamping anti-windup on the integral.
            let candidate = integral[i] + g.ki[i] * elapsed_s * e;
            integral[i] = clamped_integral(self.limits.get(i), candidate, integral[i], pd);
            u[i] = self.limits.clamp(i, pd + integral[i]);
        }
        let checked = check_result("control output", &u)
            .and(check_result("PID integral", &integral))
            .and(check_result("PID rate estimate", &rates))
            .and(check_result("PID prefiltered position", &q));
        if let Err(refused) = checked {
            self.filter = saved;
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
