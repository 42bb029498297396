//! What the ADRC family (FSMADRC, SMADRC, LADRC) shares: one observer per channel, corrected
//! each tick with the measurement and the applied input before a control law reads it.

use crate::CHANNELS;

use super::leso::Leso;
use super::{
    channel_reference, check_inputs, check_result, ControlOutput, Measurement, NonFiniteInput,
    OutputLimits,
};
use crate::reference::{ChannelSample, ReferenceSample};

/// One channel's law output: the force before limits and the gains it used (for telemetry).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LawOutput {
    pub u: f64,
    pub k: f64,
}

/// The nine observers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ObserverBank {
    leso: [Leso; CHANNELS],
    /// Correct the rate estimates with measured rates too (under a sensor suite that measures
    /// them, [`crate::sensing`]).
    rate_aided: bool,
    /// The rate correction's bandwidth per channel, rad/s.
    rate_bandwidth: [f64; CHANNELS],
}

impl ObserverBank {
    pub fn new(w_o: &[f64; CHANNELS], b0: &[f64; CHANNELS], h: f64) -> Self {
        Self {
            leso: std::array::from_fn(|i| Leso::new(w_o[i], b0[i], h)),
            rate_aided: false,
            rate_bandwidth: [0.0; CHANNELS],
        }
    }

    /// Adapts the observers to a sensor suite: bandwidths bounded by the sensors' noise and
    /// rate (when the policy says so; `limits` are the output limits, N and N m), rate aiding
    /// where rates are measured. `position_gain` is the law's gain on the position estimate
    /// (N/m, N m/rad) for the position bound; `w_c^2 / b0` when `None`.
    pub fn apply_sensing(
        &mut self,
        sensing: &crate::sensing::Sensing,
        limits: &OutputLimits,
        position_gain: Option<&[f64; CHANNELS]>,
    ) {
        let policy = &sensing.policy;
        self.rate_aided = policy.rate_aided && sensing.info.rates_measured;
        let b0 = self.leso.map(|l| l.b0());
        let limits = std::array::from_fn(|i| limits.get(i));
        self.rate_bandwidth =
            crate::sensing::rate_bandwidth_bounds(&sensing.info, policy, &b0, &limits);
        if policy.bound_bandwidth {
            let bounds = crate::sensing::bandwidth_bounds(
                &sensing.info,
                policy,
                &b0,
                &limits,
                position_gain,
            );
            for (leso, w_max) in self.leso.iter_mut().zip(bounds) {
                leso.set_bandwidth_limit(w_max);
                leso.set_max_pole_per_correction(policy.max_pole_per_sample);
                // The averaging start only for the ADRC laws' own position gain (`None`): PID's
                // and CFLC's are 3 to 15 times larger, and the early large gains then kick
                // their force to the limits (docs/results.md, "Sensing").
                leso.set_averaging_start(self.rate_aided && position_gain.is_none());
            }
        }
    }

    /// The rate to re-seat channel `i` on: the measured one, or the estimate when rates are
    /// not measured.
    fn seat_rate(&self, measurement: &Measurement, i: usize) -> f64 {
        if measurement.rates_measured {
            measurement.qd[i]
        } else {
            self.leso[i].state()[1]
        }
    }

    /// Bumpless start of every observer (see [`Leso::reset`]).
    pub fn reset(&mut self, measurement: &Measurement, u_prev: &[f64; CHANNELS]) {
        for (i, leso) in self.leso.iter_mut().enumerate() {
            leso.reset(measurement.q[i], u_prev[i]);
        }
    }

    /// Re-seats every observer on the measurement, keeping its disturbance estimate (see
    /// [`Leso::resume`]).
    pub fn resume(&mut self, measurement: &Measurement, u_applied: &[f64; CHANNELS]) {
        for (i, &u) in u_applied.iter().enumerate() {
            let y_dot = self.seat_rate(measurement, i);
            self.leso[i].resume(measurement.q[i], y_dot, u);
        }
    }

    /// Bumpless transfer from another law mid-run. Every observer is re-seated on the
    /// measurement ([`Leso::resume`]), so that the next step on it predicts onto
    /// `[y, y', z3]` and corrects nothing; its `z3` is chosen so that `law` then asks for
    /// `u_target`. The family's laws are affine in `z3` (`u = (v - z3) / b0`), so one probe at
    /// `z3 = 0` gives `v = b0 u_probe` and `z3 = b0 (u_probe - u_target)`. A non-finite result
    /// keeps the estimate the observer had.
    pub fn take_over(
        &mut self,
        measurement: &Measurement,
        reference: &ReferenceSample,
        u_applied: &[f64; CHANNELS],
        u_target: &[f64; CHANNELS],
        mut law: impl FnMut(usize, &mut Leso, &[f64; 3], &ChannelSample, f64) -> LawOutput,
    ) {
        for i in 0..CHANNELS {
            let (y, y_dot) = (measurement.q[i], self.seat_rate(measurement, i));
            let leso = &mut self.leso[i];
            let probe = law(
                i,
                leso,
                &[y, y_dot, 0.0],
                &channel_reference(reference, i),
                y,
            );
            let z3 = leso.b0() * (probe.u - u_target[i]);
            let z3 = if z3.is_finite() { z3 } else { leso.state()[2] };
            leso.take_over(y, y_dot, u_applied[i], z3);
        }
    }

    /// The observers alone, as a measurement prefilter (PID and CFLC under a sensor suite):
    /// corrects on fresh samples, predicts through held ones, and returns `[z1, z2]` per
    /// channel. The caller commits the bank only if the estimates are finite.
    pub fn observe(
        &mut self,
        measurement: &Measurement,
        u_applied: &[f64; CHANNELS],
    ) -> ([f64; CHANNELS], [f64; CHANNELS]) {
        let mut z1 = [0.0; CHANNELS];
        let mut z2 = [0.0; CHANNELS];
        for i in 0..CHANNELS {
            let z = self.channel_update(i, measurement, u_applied[i]);
            z1[i] = z[0];
            z2[i] = z[1];
        }
        (z1, z2)
    }

    /// Channel `i`'s observer on this tick: corrected when `q_i` is fresh (and with the rate
    /// sensor when rate aided), predicted otherwise.
    fn channel_update(&mut self, i: usize, measurement: &Measurement, u_applied: f64) -> [f64; 3] {
        let periods = measurement.periods;
        let leso = &mut self.leso[i];
        if measurement.is_fresh(i) {
            let interval = leso.uncorrected_periods().saturating_add(periods.max(1));
            leso.update(measurement.q[i], u_applied, periods);
            if self.rate_aided && measurement.rates_measured {
                leso.correct_rate(measurement.qd[i], self.rate_bandwidth[i], interval);
            }
            leso.state()
        } else {
            leso.predict(u_applied, periods)
        }
    }

    pub fn set_bandwidths(&mut self, w_o: &[f64; CHANNELS]) {
        for (leso, &w) in self.leso.iter_mut().zip(w_o) {
            leso.set_bandwidth(w);
        }
    }

    /// One tick. Corrects each observer with `q_i` and `u_applied_i` (held over the
    /// measurement's `periods`) when `q_i` is a fresh sample, and only predicts when the sensor
    /// held it; then asks `law` for the
    /// channel's force given the fresh estimates; `law` may retune the observer for the next
    /// tick. The new state is committed only if every input, estimate and output is finite.
    pub fn step(
        &mut self,
        limits: &OutputLimits,
        measurement: &Measurement,
        reference: &ReferenceSample,
        u_applied: &[f64; CHANNELS],
        mut law: impl FnMut(usize, &mut Leso, &[f64; 3], &ChannelSample, f64) -> LawOutput,
    ) -> Result<ControlOutput, NonFiniteInput> {
        check_inputs(measurement, reference, u_applied)?;
        let mut next = *self;
        let mut out = ControlOutput::default();
        for (i, &u) in u_applied.iter().enumerate() {
            let y = measurement.q[i];
            let z = next.channel_update(i, measurement, u);
            let leso = &mut next.leso[i];
            let law_output = law(i, leso, &z, &channel_reference(reference, i), y);
            out.u[i] = limits.clamp(i, law_output.u);
            let d = &mut out.diagnostics;
            [d.z1[i], d.z2[i], d.z3[i]] = z;
            d.k[i] = law_output.k;
            d.w_o[i] = leso.bandwidth();
        }
        let d = &out.diagnostics;
        check_result("observer estimate z1", &d.z1)?;
        check_result("observer estimate z2", &d.z2)?;
        check_result("observer estimate z3", &d.z3)?;
        check_result("control output", &out.u)?;
        *self = next;
        Ok(out)
    }
}
