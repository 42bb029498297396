//! What the ADRC family (FSMADRC, SMADRC, LADRC) shares: one observer per channel, corrected
//! each tick with the measurement and the applied input before a control law reads it.
//!
//! Where the input gains come from (`b0_mode`):
//! * `fixed`, `model`: channel i's observer models `y_i'' = b0_i u_i + xi_i` (eq. 23), `b0`
//!   constant or `(M(q)^-1)_ii` of the nominal model each tick; everything the other channels'
//!   inputs do to channel i is part of `xi_i`.
//! * `decoupled`: the observers work in accelerations. The applied input enters as the
//!   nominal acceleration it gives, `a = M^-1 u` (so `b0 = 1`), and the laws' outputs are
//!   accelerations mapped to forces by `u = M a`, with `M` the nominal `M(q)`. What the channels
//!   do to each other through the inertia is then part of the model, not of `xi`: with the
//!   payload held, the joints and the hull's attitude are strongly coupled, and with diagonal
//!   gains the observers must be several times faster than the loops to keep up with it.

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

/// The nominal inertia `M` at one configuration and its inverse, row-major (kg, kg m, kg m^2
/// entries in q-coordinates): what `b0_mode = "decoupled"` maps the inputs through.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InputCoupling {
    pub m: [[f64; CHANNELS]; CHANNELS],
    pub m_inv: [[f64; CHANNELS]; CHANNELS],
}

impl InputCoupling {
    fn times(a: &[[f64; CHANNELS]; CHANNELS], v: &[f64; CHANNELS]) -> [f64; CHANNELS] {
        a.map(|row| row.iter().zip(v).map(|(a, v)| a * v).sum())
    }

    /// The nominal acceleration of the force `u`, `M^-1 u`.
    pub fn acceleration(&self, u: &[f64; CHANNELS]) -> [f64; CHANNELS] {
        Self::times(&self.m_inv, u)
    }

    /// The force that gives the acceleration `a`, `M a`.
    pub fn force(&self, a: &[f64; CHANNELS]) -> [f64; CHANNELS] {
        Self::times(&self.m, a)
    }
}

/// The share of the gap a first-order low-pass of bandwidth `w_rad_s` closes in one period
/// `h_s`: `1 - exp(-w h)`.
fn low_pass_gain(w_rad_s: f64, h_s: f64) -> f64 {
    -(-w_rad_s * h_s).exp_m1()
}

/// One period of a first-order low-pass from `state` towards `target` with `gain`
/// ([`low_pass_gain`]); a gain of 1 (no filter) gives `target` itself, bit for bit (the update
/// `state + (target - state)` is not exact when the two differ in sign).
fn low_pass_step(state: f64, target: f64, gain: f64) -> f64 {
    if gain < 1.0 {
        state + gain * (target - state)
    } else {
        target
    }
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
    /// The coupling the last step's command was formed with (`decoupled` only): the applied
    /// input is read back through it.
    coupling: Option<InputCoupling>,
    /// The coupling at the configuration of the coming step.
    next_coupling: Option<InputCoupling>,
    /// Input gains for the coming step, if they change (`b0_mode = "model"`): the step
    /// predicts with the gains of the period the applied input acted over, then switches to
    /// these before its law runs.
    next_b0: Option<[f64; CHANNELS]>,
    /// Per channel, the share of the gap to the disturbance estimate the laws' compensation
    /// closes each period (1: the estimate itself; [`crate::sensing::SensingPolicy::compensation_bandwidth_rad_s`]).
    compensation_gain: [f64; CHANNELS],
    /// The disturbance estimate the laws compensate: `z3` low-passed by `compensation_gain`.
    compensation: [f64; CHANNELS],
    /// How the laws receive position jumps ([`crate::sensing::SensingPolicy::jump_time_s`]).
    jumps: JumpSmoothing,
    /// Per channel, the share of the gap from the applied command to the law's the next
    /// command closes (1: the law's command itself;
    /// [`crate::sensing::SensingPolicy::command_bandwidth_factor`]).
    command_gain: [f64; CHANNELS],
}

/// The state an [`ObserverBank`] step changes ([`ObserverBank::save`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct SavedObservers {
    leso: [Leso; CHANNELS],
    compensation: [f64; CHANNELS],
    jumps: JumpSmoothing,
}

/// The part of the position estimates' jumps the laws do not see yet, per channel
/// ([`crate::sensing::SensingPolicy::jump_time_s`]): the laws read `z1 - offset` and
/// `z2 - offset'`, and the offset decays by `decay` per period.
#[derive(Debug, Clone, Copy, PartialEq)]
struct JumpSmoothing {
    /// A correction's step of `z1` beyond this reaches the offset (m, rad; infinite: off).
    threshold: [f64; CHANNELS],
    /// At a start, the gap from the reference up to this reaches the offset (m, rad).
    start_gap: [f64; CHANNELS],
    decay_per_period: f64,
    time_s: f64,
    offset: [f64; CHANNELS],
    /// The next step seats the offset on the reference's gap (after a reset).
    seat_on_reference: bool,
}

impl JumpSmoothing {
    fn off() -> Self {
        Self {
            threshold: [f64::INFINITY; CHANNELS],
            start_gap: [0.0; CHANNELS],
            decay_per_period: 0.0,
            time_s: 0.0,
            offset: [0.0; CHANNELS],
            seat_on_reference: false,
        }
    }

    fn is_on(&self) -> bool {
        self.time_s > 0.0
    }

    /// Channel `i` after a step: `prior` the prediction a fresh sample corrected to `z`
    /// (`None` when the sample was held), `periods` since the last step, `reference` the
    /// channel's reference position now. Returns the estimate as the laws read it.
    fn step(
        &mut self,
        i: usize,
        prior: Option<f64>,
        z: &[f64; 3],
        periods: u32,
        reference: f64,
    ) -> [f64; 3] {
        if !self.is_on() {
            return *z;
        }
        let offset = &mut self.offset[i];
        *offset *= self.decay_per_period.powi(periods.max(1) as i32);
        if let Some(prior) = prior {
            let jump = z[0] - prior;
            let threshold = self.threshold[i];
            *offset += jump - jump.clamp(-threshold, threshold);
        }
        if self.seat_on_reference {
            let gap = self.start_gap[i];
            *offset = (z[0] - reference).clamp(-gap, gap);
        }
        [z[0] - *offset, z[1] + *offset / self.time_s, z[2]]
    }
}

impl ObserverBank {
    pub fn new(w_o: &[f64; CHANNELS], b0: &[f64; CHANNELS], h: f64) -> Self {
        Self {
            leso: std::array::from_fn(|i| Leso::new(w_o[i], b0[i], h)),
            rate_aided: false,
            rate_bandwidth: [0.0; CHANNELS],
            coupling: None,
            next_coupling: None,
            next_b0: None,
            compensation_gain: [1.0; CHANNELS],
            compensation: [0.0; CHANNELS],
            jumps: JumpSmoothing::off(),
            command_gain: [1.0; CHANNELS],
        }
    }

    /// Decouples the inputs through `coupling` from the next step on (see the module docs);
    /// the observers' `b0` become 1.
    pub fn set_input_coupling(&mut self, coupling: &InputCoupling) {
        self.next_coupling = Some(*coupling);
        self.next_b0 = Some([1.0; CHANNELS]);
    }

    /// The input as the observers see it: the force, or its nominal acceleration when
    /// decoupled.
    fn observed_input(&self, u: &[f64; CHANNELS]) -> [f64; CHANNELS] {
        match &self.coupling {
            Some(coupling) => coupling.acceleration(u),
            None => *u,
        }
    }

    /// The input gains from the next step on (see `next_b0`).
    pub fn set_input_gains(&mut self, b0: &[f64; CHANNELS]) {
        self.next_b0 = Some(*b0);
    }

    /// Takes up gains set since the last step at once (before a reset, resume or take-over,
    /// which have no prediction to make with the old ones).
    fn apply_input_gains(&mut self) {
        self.take_up_next_coupling();
        if let Some(b0) = self.next_b0.take() {
            for (leso, &b) in self.leso.iter_mut().zip(&b0) {
                leso.set_b0(b);
            }
        }
    }

    /// The coupling set since the last step becomes the one the inputs are read through.
    fn take_up_next_coupling(&mut self) {
        if let Some(coupling) = self.next_coupling.take() {
            self.coupling = Some(coupling);
        }
    }

    /// Adapts the observers to a sensor suite: Kalman gains from the sensors' noise and the
    /// disturbance model (the default policy, [`crate::kalman`]; `limits` are the output
    /// limits, N and N m, and the observers' `b0` now sets the disturbance's reach), or
    /// bandwidths bounded by the sensors' noise and rate with rate aiding where rates are
    /// measured. `position_gain` is the law's gain on the position estimate
    /// (N/m, N m/rad) for the position bound; `averaging_start` starts rate-aided observers by
    /// averaging the first fixes (the ADRC laws; see below).
    pub fn apply_sensing(
        &mut self,
        sensing: &crate::sensing::Sensing,
        limits: &OutputLimits,
        position_gain: &[f64; CHANNELS],
        averaging_start: bool,
    ) {
        let policy = &sensing.policy;
        let b0 = self.leso.map(|l| l.b0());
        let limits: [f64; CHANNELS] = std::array::from_fn(|i| limits.get(i));
        if policy.kalman {
            // The covariance weighs position and rate samples, gaps, latency and the start;
            // the bandwidth bounds below are the design it replaces.
            self.rate_aided = sensing.info.rates_measured;
            for (i, leso) in self.leso.iter_mut().enumerate() {
                leso.set_kalman(Some(policy.channel_noise(
                    &sensing.info,
                    i,
                    b0[i],
                    limits[i],
                )));
            }
            if policy.jump_time_s > 0.0 {
                let h = self.leso[0].sample_period();
                let mut jumps = JumpSmoothing::off();
                jumps.time_s = policy.jump_time_s;
                jumps.decay_per_period = (-h / policy.jump_time_s).exp();
                for i in 0..CHANNELS {
                    let (_, periods) = self.sample_interval(sensing, i);
                    if let Some(steps) = self.leso[i].settled_sample_steps(periods) {
                        jumps.threshold[i] = 3.0 * steps.std_of(&[1.0, 0.0, 0.0]);
                    }
                    jumps.start_gap[i] = 3.0 * sensing.info.position_var(i).sqrt();
                }
                self.jumps = jumps;
            }
            return;
        }
        self.rate_aided = policy.rate_aided && sensing.info.rates_measured;
        self.rate_bandwidth =
            crate::sensing::rate_bandwidth_bounds(&sensing.info, policy, &b0, &limits);
        if policy.bound_bandwidth {
            let bounds = crate::sensing::bandwidth_bounds(
                &sensing.info,
                policy,
                &b0,
                &limits,
                Some(position_gain),
            );
            for (leso, w_max) in self.leso.iter_mut().zip(bounds) {
                leso.set_bandwidth_limit(w_max);
                leso.set_max_pole_per_correction(policy.max_pole_per_sample);
                // The averaging start only for the ADRC laws: PID's and CFLC's position gains
                // are 3 to 15 times larger, and the early large gains then kick their force to
                // the limits (docs/results.md, "Sensing").
                leso.set_averaging_start(self.rate_aided && averaging_start);
            }
        }
    }

    /// Channel `i`'s sample interval under `sensing`, s, and in periods.
    fn sample_interval(&self, sensing: &crate::sensing::Sensing, i: usize) -> (f64, u32) {
        let h = self.leso[i].sample_period();
        let t = sensing.info.sample_interval_s[i].max(h);
        (t, (t / h).round().max(1.0) as u32)
    }

    /// Per channel, the factor on a law's closed-loop bandwidth that holds the command
    /// variation its sensor's samples cause to the policy's budget
    /// ([`crate::sensing::law_bandwidth_scale`]), for a law that follows the estimate by
    /// `laws[i]`. Where the disturbance estimate's own steps, through the compensation, already
    /// exceed the budget, the target is [`crate::sensing::LAW_SHARE_OVER_DISTURBANCE`] times
    /// those steps instead: slowing the law cannot remove them. Under the policy's
    /// [`crate::sensing::SensingPolicy::nyquist_bound`] the factor is also held to
    /// [`crate::sensing::nyquist_scale`]. All ones without the Kalman correction. Set-up only.
    pub fn law_bandwidth_scales(
        &self,
        sensing: &crate::sensing::Sensing,
        laws: &[crate::sensing::LawWeights; CHANNELS],
    ) -> [f64; CHANNELS] {
        use crate::sensing::{command_variation_per_s, nyquist_scale, LawWeights};
        let policy = &sensing.policy;
        let budget = policy.command_variation_budget_per_s;
        std::array::from_fn(|i| {
            let (t, periods) = self.sample_interval(sensing, i);
            // The covariance's settled steps exist under the Kalman correction only.
            let Some(steps) = self.leso[i].settled_sample_steps(periods) else {
                return 1.0;
            };
            let nyquist = if policy.nyquist_bound {
                nyquist_scale(laws[i].natural_frequency_rad_s, t)
            } else {
                1.0
            };
            if budget <= 0.0 {
                return nyquist;
            }
            let disturbance_only = command_variation_per_s(
                &steps,
                &LawWeights {
                    position_gain: 0.0,
                    rate_gain: 0.0,
                    ..laws[i]
                },
                t,
            );
            let target = budget.max(crate::sensing::LAW_SHARE_OVER_DISTURBANCE * disturbance_only);
            crate::sensing::law_bandwidth_scale(&steps, &laws[i], t, target).min(nyquist)
        })
    }

    /// Adapts the observers of an ADRC law to a sensor suite ([`ObserverBank::apply_sensing`],
    /// with the averaging start) and returns the factors on the law's closed-loop bandwidth
    /// ([`ObserverBank::law_bandwidth_scales`]). `loop_gains[i]` are the law's `(p, d)` on the
    /// position and rate errors in `q''` per unit; the position bound reads `p / b0`, the
    /// law's gain in force units.
    pub fn apply_sensing_for_law(
        &mut self,
        sensing: &crate::sensing::Sensing,
        limits: &OutputLimits,
        loop_gains: &[(f64, f64); CHANNELS],
    ) -> [f64; CHANNELS] {
        let b0 = self.b0();
        let position_gain = std::array::from_fn(|i| loop_gains[i].0 / b0[i]);
        self.apply_sensing(sensing, limits, &position_gain, true);
        let w = sensing.policy.compensation_bandwidth_rad_s;
        if sensing.policy.kalman && w > 0.0 {
            for (gain, leso) in self.compensation_gain.iter_mut().zip(&self.leso) {
                *gain = low_pass_gain(w, leso.sample_period());
            }
        }
        let laws = std::array::from_fn(|i| {
            let (_, periods) = self.sample_interval(sensing, i);
            let per_interval = 1.0 - (1.0 - self.compensation_gain[i]).powi(periods as i32);
            crate::sensing::LawWeights {
                position_gain: loop_gains[i].0,
                rate_gain: loop_gains[i].1,
                compensation_share: crate::sensing::compensation_step_share(per_interval),
                command_per_acceleration: sensing
                    .acceleration_cost
                    .map_or(1.0 / (b0[i] * limits.get(i)).abs(), |cost| cost[i]),
                natural_frequency_rad_s: loop_gains[i].0.abs().sqrt(),
            }
        });
        let scales = self.law_bandwidth_scales(sensing, &laws);
        let factor = sensing.policy.command_bandwidth_factor;
        if sensing.policy.kalman && factor > 0.0 {
            for (i, gain) in self.command_gain.iter_mut().enumerate() {
                let w = factor * loop_gains[i].1 * scales[i];
                *gain = low_pass_gain(w, self.leso[i].sample_period());
            }
        }
        scales
    }

    /// The observers' input gains `b0` now.
    pub fn b0(&self) -> [f64; CHANNELS] {
        self.leso.map(|l| l.b0())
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
        self.apply_input_gains();
        let u_prev = self.observed_input(u_prev);
        for (i, leso) in self.leso.iter_mut().enumerate() {
            leso.reset(measurement.q[i], u_prev[i]);
            self.compensation[i] = leso.state()[2];
        }
        self.jumps.offset = [0.0; CHANNELS];
        self.jumps.seat_on_reference = self.jumps.is_on();
    }

    /// Re-seats every observer on the measurement, keeping its disturbance estimate (see
    /// [`Leso::resume`]).
    pub fn resume(&mut self, measurement: &Measurement, u_applied: &[f64; CHANNELS]) {
        self.apply_input_gains();
        let u_applied = self.observed_input(u_applied);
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
        self.apply_input_gains();
        let u_applied = self.observed_input(u_applied);
        let u_target = self.observed_input(u_target);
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
            self.compensation[i] = z3;
        }
        self.jumps.offset = [0.0; CHANNELS];
        self.jumps.seat_on_reference = false;
    }

    /// The observers alone, as a measurement prefilter (PID and CFLC under a sensor suite):
    /// corrects on fresh samples, predicts through held ones, and returns `[z1, z2]` per
    /// channel. A caller that refuses non-finite estimates puts back what
    /// [`ObserverBank::save`] kept before.
    pub fn observe(
        &mut self,
        measurement: &Measurement,
        reference: &ReferenceSample,
        u_applied: &[f64; CHANNELS],
    ) -> ([f64; CHANNELS], [f64; CHANNELS]) {
        let mut z1 = [0.0; CHANNELS];
        let mut z2 = [0.0; CHANNELS];
        for i in 0..CHANNELS {
            let (_, seen) = self.channel_update(i, measurement, u_applied[i], reference.pos[i]);
            z1[i] = seen[0];
            z2[i] = seen[1];
        }
        self.jumps.seat_on_reference = false;
        (z1, z2)
    }

    /// Channel `i`'s observer on this tick: corrected when `q_i` is fresh (and with the rate
    /// sensor when rate aided), predicted otherwise. Returns the estimate and the estimate as
    /// the laws read it (the position jumps not yet passed on taken out, [`JumpSmoothing`]);
    /// `reference` is the channel's reference position, for the start's offset.
    fn channel_update(
        &mut self,
        i: usize,
        measurement: &Measurement,
        u_applied: f64,
        reference: f64,
    ) -> ([f64; 3], [f64; 3]) {
        let periods = measurement.periods;
        let leso = &mut self.leso[i];
        let (z, prior) = if measurement.is_fresh(i) {
            let prior = leso.predicted(u_applied, periods)[0];
            let interval = leso.uncorrected_periods().saturating_add(periods.max(1));
            leso.update(measurement.q[i], u_applied, periods);
            if self.rate_aided && measurement.rates_measured {
                leso.correct_rate(measurement.qd[i], self.rate_bandwidth[i], interval);
            }
            (leso.state(), Some(prior))
        } else {
            (leso.predict(u_applied, periods), None)
        };
        let seen = self.jumps.step(i, prior, &z, periods, reference);
        (z, seen)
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
        law: impl FnMut(usize, &mut Leso, &[f64; 3], &ChannelSample, f64) -> LawOutput,
    ) -> Result<ControlOutput, NonFiniteInput> {
        check_inputs(measurement, reference, u_applied)?;
        // The last period's input as the observers model it, through the coupling it was
        // commanded under; the law then works with the coupling at this configuration.
        let observed = self.observed_input(u_applied);
        let saved = self.save();
        let result = self.update(limits, measurement, reference, u_applied, &observed, law);
        match result {
            Ok(_) => {
                // The laws already switched the observers' b0 channel by channel.
                self.take_up_next_coupling();
                self.next_b0 = None;
                self.jumps.seat_on_reference = false;
            }
            Err(_) => self.restore(&saved),
        }
        result
    }

    /// What a step or an observation changes, to put back when its result is refused.
    /// Copying only this (about half the bank; the couplings stay out) instead of the whole
    /// bank twice per tick took FSMADRC's step from about 3 us to under 1 us.
    pub(crate) fn save(&self) -> SavedObservers {
        SavedObservers {
            leso: self.leso,
            compensation: self.compensation,
            jumps: self.jumps,
        }
    }

    /// Puts back what [`ObserverBank::save`] kept.
    pub(crate) fn restore(&mut self, saved: &SavedObservers) {
        self.leso = saved.leso;
        self.compensation = saved.compensation;
        self.jumps = saved.jumps;
    }

    /// [`ObserverBank::step`] after its input checks, in place: every channel's observer and
    /// law, then the command through the coming step's coupling, checked.
    fn update(
        &mut self,
        limits: &OutputLimits,
        measurement: &Measurement,
        reference: &ReferenceSample,
        u_applied: &[f64; CHANNELS],
        observed: &[f64; CHANNELS],
        mut law: impl FnMut(usize, &mut Leso, &[f64; 3], &ChannelSample, f64) -> LawOutput,
    ) -> Result<ControlOutput, NonFiniteInput> {
        let mut out = ControlOutput::default();
        let mut law_u = [0.0; CHANNELS];
        for (i, &u) in observed.iter().enumerate() {
            let y = measurement.q[i];
            let (z, seen) = self.channel_update(i, measurement, u, reference.pos[i]);
            let (compensation, gain) = (&mut self.compensation[i], self.compensation_gain[i]);
            // Unfiltered (perfect sensing) the law gets `z3` itself, bit for bit.
            *compensation = low_pass_step(*compensation, z[2], gain);
            let z_law = [seen[0], seen[1], *compensation];
            let leso = &mut self.leso[i];
            if let Some(b0) = &self.next_b0 {
                leso.set_b0(b0[i]);
            }
            let law_output = law(i, leso, &z_law, &channel_reference(reference, i), y);
            law_u[i] = law_output.u;
            let d = &mut out.diagnostics;
            [d.z1[i], d.z2[i], d.z3[i]] = z;
            d.k[i] = law_output.k;
            d.w_o[i] = leso.bandwidth();
        }
        // Decoupled, the laws asked for accelerations: `u = M a`.
        let force = match self.next_coupling.as_ref().or(self.coupling.as_ref()) {
            Some(coupling) => coupling.force(&law_u),
            None => law_u,
        };
        for (i, u) in out.u.iter_mut().enumerate() {
            // Under a sensor suite the command moves from the applied one by its share of the
            // gap; without, the law's command itself, bit for bit.
            let commanded = low_pass_step(u_applied[i], force[i], self.command_gain[i]);
            *u = limits.clamp(i, commanded);
        }
        let d = &out.diagnostics;
        check_result("observer estimate z1", &d.z1)?;
        check_result("observer estimate z2", &d.z2)?;
        check_result("observer estimate z3", &d.z3)?;
        check_result("control output", &out.u)?;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_refused_for_its_result_leaves_the_bank_as_it_was() {
        let limits = OutputLimits::new([100.0; CHANNELS]).unwrap();
        let mut bank = ObserverBank::new(&[300.0; CHANNELS], &[0.5; CHANNELS], 1e-3);
        let mut q = [0.0; CHANNELS];
        bank.reset(&Measurement::next(q, [0.0; CHANNELS]), &[0.0; CHANNELS]);
        let reference = ReferenceSample::default();
        let steady = |_: usize, _: &mut Leso, z: &[f64; 3], _: &ChannelSample, _: f64| LawOutput {
            u: -z[0],
            k: 1.0,
        };
        for k in 1..20 {
            q[4] = 1e-3 * k as f64;
            bank.step(
                &limits,
                &Measurement::next(q, [0.0; CHANNELS]),
                &reference,
                &[1.0; CHANNELS],
                steady,
            )
            .expect("finite");
        }
        let before = bank;
        // The law retunes every observer and then gives a non-finite force on channel 6.
        let failing = |i: usize, leso: &mut Leso, _: &[f64; 3], _: &ChannelSample, _: f64| {
            leso.set_bandwidth(50.0);
            LawOutput {
                u: if i == 6 { f64::NAN } else { 0.0 },
                k: 1.0,
            }
        };
        q[4] = 0.05;
        let refused = bank.step(
            &limits,
            &Measurement::next(q, [0.0; CHANNELS]),
            &reference,
            &[1.0; CHANNELS],
            failing,
        );
        assert!(refused.is_err());
        assert_eq!(bank, before);
        // And it steps on from there as if the refused step had not happened.
        let mut twin = before;
        let next = Measurement::next(q, [0.0; CHANNELS]);
        let a = bank
            .step(&limits, &next, &reference, &[1.0; CHANNELS], steady)
            .unwrap();
        let b = twin
            .step(&limits, &next, &reference, &[1.0; CHANNELS], steady)
            .unwrap();
        assert_eq!(a.u, b.u);
        assert_eq!(bank, twin);
    }

    fn smoothing() -> JumpSmoothing {
        let mut jumps = JumpSmoothing::off();
        jumps.time_s = 1.0;
        jumps.decay_per_period = (-1e-3_f64).exp();
        jumps.threshold = [0.01; CHANNELS];
        jumps.start_gap = [0.15; CHANNELS];
        jumps
    }

    #[test]
    fn a_jump_the_noise_does_not_explain_reaches_the_laws_over_its_time_constant() {
        let mut jumps = smoothing();
        // A step within the threshold passes at once.
        let seen = jumps.step(0, Some(0.0), &[0.005, 0.0, 0.0], 1, 0.0);
        assert_eq!(seen, [0.005, 0.0, 0.0]);
        // A 0.2 m correction: 0.01 passes, the rest is taken out and comes back with its rate.
        let seen = jumps.step(0, Some(0.0), &[0.2, 0.0, 0.0], 1, 0.0);
        assert!((seen[0] - 0.01).abs() < 1e-12, "{seen:?}");
        assert!((seen[1] - 0.19).abs() < 1e-12, "{seen:?}");
        // One time constant later, held samples only: exp(-1) of the offset is left.
        let mut seen = seen;
        for _ in 0..1000 {
            seen = jumps.step(0, None, &[0.2, 0.0, 0.0], 1, 0.0);
        }
        let left = 0.2 - seen[0];
        assert!((left / 0.19 - (-1.0_f64).exp()).abs() < 1e-9, "{left}");
        // Other channels never saw it.
        assert_eq!(
            jumps.step(1, None, &[0.3, 0.1, 0.0], 1, 0.0),
            [0.3, 0.1, 0.0]
        );
    }

    #[test]
    fn a_start_off_the_reference_is_taken_in_up_to_the_samples_noise() {
        let mut jumps = smoothing();
        jumps.seat_on_reference = true;
        let near = jumps.step(0, None, &[1.1, 0.0, 0.0], 1, 1.0);
        assert!((near[0] - 1.0).abs() < 1e-12, "{near:?}");
        let far = jumps.step(1, None, &[2.0, 0.0, 0.0], 1, 1.0);
        assert!((far[0] - (2.0 - 0.15)).abs() < 1e-12, "{far:?}");
        // Off, the estimate passes as it is.
        let mut off = JumpSmoothing::off();
        off.seat_on_reference = true;
        assert_eq!(
            off.step(0, Some(0.0), &[2.0, 1.0, 3.0], 1, 1.0),
            [2.0, 1.0, 3.0]
        );
    }
}
