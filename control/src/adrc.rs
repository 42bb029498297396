//! The tick of the ADRC family (FSMADRC, SMADRC, LADRC): the shaping stage around the paper's
//! blocks.
//!
//! The blocks are one observer per channel (eq. 26-29) and a law reading them (the sliding law
//! of eq. 30-33, with the fuzzy tuner for FSMADRC; LADRC's PD), behind [`AdrcBlocks`]. The
//! shaping stage ([`Shaping`]) runs them each tick in one stated order ([`Shaping::step`]):
//! it maps the inputs through the vehicle's inertia, holds back position jumps the sensors'
//! noise does not explain, low-passes the disturbance estimate the laws cancel and the command
//! they give. Under perfect sensing and without decoupling each of these passes its input
//! through bit for bit, and the tick is the paper's.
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

use fsmadrc::{ChannelReference, Estimator};

use crate::observer::{observe, reset_all, resume_all, seat_rate, Observed, Observer};
use crate::reference::ReferenceSample;
use crate::{
    channel_reference, check_inputs, check_result, ControlOutput, Measurement, NonFiniteInput,
    OutputLimits, CHANNELS,
};

/// One channel's law output: the input before limits and the gain it used (for telemetry).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LawOutput {
    pub u: f64,
    pub k: f64,
}

/// The paper's blocks of one ADRC law: an observer per channel and the law that reads them.
pub(crate) trait AdrcBlocks {
    fn observers(&self) -> &[Observer; CHANNELS];

    fn observers_mut(&mut self) -> &mut [Observer; CHANNELS];

    /// Bumpless start of every observer from the measured `q` and the input applied last (as
    /// the observers model it); a law that tunes its observers starts them at its resting
    /// bandwidths.
    fn reset(&mut self, q: &[f64; CHANNELS], u_prev: &[f64; CHANNELS]) {
        reset_all(self.observers_mut(), q, u_prev);
    }

    /// Channel `i`'s input from the estimate `z` as the shaping stage hands it on, the
    /// channel's reference and its measured position `y`. A law may retune the channel's
    /// observer here, for its next correction.
    fn control(
        &mut self,
        i: usize,
        z: &[f64; 3],
        reference: &ChannelReference,
        y: f64,
    ) -> LawOutput;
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
pub(crate) fn low_pass_gain(w_rad_s: f64, h_s: f64) -> f64 {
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

/// The coupling the inputs are mapped through and the input gains set for the coming step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct InputGains {
    /// The coupling the last step's command was formed with (`decoupled` only): the applied
    /// input is read back through it.
    coupling: Option<InputCoupling>,
    /// The coupling at the configuration of the coming step.
    next_coupling: Option<InputCoupling>,
    /// Input gains for the coming step, if they change (`b0_mode = "model"`; 1 when
    /// decoupled): the step predicts with the gains of the period the applied input acted
    /// over, then switches to these before its law runs.
    next_b0: Option<[f64; CHANNELS]>,
}

impl InputGains {
    /// The input as the observers see it: the force, or its nominal acceleration when
    /// decoupled.
    fn observed(&self, u: &[f64; CHANNELS]) -> [f64; CHANNELS] {
        match &self.coupling {
            Some(coupling) => coupling.acceleration(u),
            None => *u,
        }
    }

    /// The force of the laws' outputs: themselves, or `M a` at the coming step's
    /// configuration when decoupled.
    fn force(&self, a: &[f64; CHANNELS]) -> [f64; CHANNELS] {
        match self.next_coupling.as_ref().or(self.coupling.as_ref()) {
            Some(coupling) => coupling.force(a),
            None => *a,
        }
    }

    /// Takes up what was set since the last step at once (before a reset, resume or
    /// take-over, which have no prediction to make with the old gains).
    fn take_up(&mut self, observers: &mut [Observer; CHANNELS]) {
        self.take_up_coupling();
        if let Some(b0) = self.next_b0.take() {
            for (observer, &b) in observers.iter_mut().zip(&b0) {
                observer.set_b0(b);
            }
        }
    }

    /// The coupling set since the last step becomes the one the inputs are read through.
    fn take_up_coupling(&mut self) {
        if let Some(coupling) = self.next_coupling.take() {
            self.coupling = Some(coupling);
        }
    }

    /// The coming step's input gains, for its laws (the observers predicted with the last
    /// period's).
    fn switch_b0(&self, observers: &mut [Observer; CHANNELS]) {
        if let Some(b0) = &self.next_b0 {
            for (observer, &b) in observers.iter_mut().zip(b0) {
                observer.set_b0(b);
            }
        }
    }

    /// After a step: the coupling it commanded through is the one its input will be read back
    /// through, and the gains it switched to are the observers' own.
    fn step_taken(&mut self) {
        self.take_up_coupling();
        self.next_b0 = None;
    }
}

/// The part of the position estimates' jumps the laws do not see yet, per channel
/// ([`crate::sensing::SensingPolicy::jump_time_s`]): the laws read `z1 - offset` and
/// `z2 - offset'`, and the offset decays by `decay` per period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct JumpSmoothing {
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
    /// Jumps reach the laws at once.
    pub fn off() -> Self {
        Self {
            threshold: [f64::INFINITY; CHANNELS],
            start_gap: [0.0; CHANNELS],
            decay_per_period: 0.0,
            time_s: 0.0,
            offset: [0.0; CHANNELS],
            seat_on_reference: false,
        }
    }

    /// Jumps beyond `threshold` (m, rad) per correction, and at a start the gap from the
    /// reference up to `start_gap`, reach the laws over `time_s` (positive) on a loop of
    /// period `h` (s).
    pub fn new(
        time_s: f64,
        h: f64,
        threshold: [f64; CHANNELS],
        start_gap: [f64; CHANNELS],
    ) -> Self {
        Self {
            threshold,
            start_gap,
            decay_per_period: (-h / time_s).exp(),
            time_s,
            ..Self::off()
        }
    }

    fn is_on(&self) -> bool {
        self.time_s > 0.0
    }

    /// After a reset: no offset yet, and the next step seats it on the reference's gap.
    pub fn restart(&mut self) {
        self.offset = [0.0; CHANNELS];
        self.seat_on_reference = self.is_on();
    }

    /// After a take-over: no offset, and none seated on the reference.
    fn clear(&mut self) {
        self.offset = [0.0; CHANNELS];
        self.seat_on_reference = false;
    }

    /// After a step: the start's offset is seated.
    pub fn step_taken(&mut self) {
        self.seat_on_reference = false;
    }

    /// Every channel after a step ([`JumpSmoothing::step`]).
    pub fn step_all(
        &mut self,
        observed: &Observed,
        periods: u32,
        reference: &[f64; CHANNELS],
    ) -> [[f64; 3]; CHANNELS] {
        std::array::from_fn(|i| {
            self.step(i, observed.prior[i], &observed.z[i], periods, reference[i])
        })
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

/// The shaping stage's gains, as the set-up gives them ([`crate::sensing`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ShapingGains {
    /// How position jumps reach the laws.
    pub jumps: JumpSmoothing,
    /// Per channel, the share of the gap to the disturbance estimate the laws' compensation
    /// closes each period (1: the estimate itself).
    pub compensation_gain: [f64; CHANNELS],
    /// Per channel, the share of the gap from the applied command to the law's the next
    /// command closes (1: the law's command itself).
    pub command_gain: [f64; CHANNELS],
}

impl ShapingGains {
    /// Perfect sensing: every filter passes its input through.
    pub fn pass_through() -> Self {
        Self {
            jumps: JumpSmoothing::off(),
            compensation_gain: [1.0; CHANNELS],
            command_gain: [1.0; CHANNELS],
        }
    }
}

/// The shaping stage of an ADRC law (module docs).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Shaping {
    inputs: InputGains,
    jumps: JumpSmoothing,
    compensation_gain: [f64; CHANNELS],
    /// The disturbance estimate the laws cancel: `z3` low-passed by `compensation_gain`.
    compensation: [f64; CHANNELS],
    command_gain: [f64; CHANNELS],
}

impl Shaping {
    pub fn new(gains: &ShapingGains) -> Self {
        Self {
            inputs: InputGains::default(),
            jumps: gains.jumps,
            compensation_gain: gains.compensation_gain,
            compensation: [0.0; CHANNELS],
            command_gain: gains.command_gain,
        }
    }

    /// Decouples the inputs through `coupling` from the next step on (module docs); the
    /// observers' `b0` become 1.
    pub fn set_input_coupling(&mut self, coupling: &InputCoupling) {
        self.inputs.next_coupling = Some(*coupling);
        self.inputs.next_b0 = Some([1.0; CHANNELS]);
    }

    /// The input gains from the next step on.
    pub fn set_input_gains(&mut self, b0: &[f64; CHANNELS]) {
        self.inputs.next_b0 = Some(*b0);
    }

    /// Bumpless start of the blocks' observers (see [`Estimator::reset`]).
    pub fn reset(
        &mut self,
        blocks: &mut impl AdrcBlocks,
        measurement: &Measurement,
        u_prev: &[f64; CHANNELS],
    ) {
        self.inputs.take_up(blocks.observers_mut());
        let u_prev = self.inputs.observed(u_prev);
        blocks.reset(&measurement.q, &u_prev);
        self.compensation = blocks.observers().map(|o| o.state()[2]);
        self.jumps.restart();
    }

    /// Re-seats the blocks' observers on the measurement, keeping their disturbance estimates
    /// (see [`Estimator::resume`]).
    pub fn resume(
        &mut self,
        blocks: &mut impl AdrcBlocks,
        measurement: &Measurement,
        u_applied: &[f64; CHANNELS],
    ) {
        self.inputs.take_up(blocks.observers_mut());
        let u_applied = self.inputs.observed(u_applied);
        resume_all(blocks.observers_mut(), measurement, &u_applied);
    }

    /// Bumpless transfer from another law mid-run. Every observer is re-seated on the
    /// measurement ([`Estimator::resume`]), so that the next step on it predicts onto
    /// `[y, y', z3]` and corrects nothing; its `z3` is chosen so that the law then asks for
    /// `u_target`. The family's laws are affine in `z3` (`u = (v - z3) / b0`), so one probe at
    /// `z3 = 0` gives `v = b0 u_probe` and `z3 = b0 (u_probe - u_target)`. A non-finite result
    /// keeps the estimate the observer had.
    pub fn take_over(
        &mut self,
        blocks: &mut impl AdrcBlocks,
        measurement: &Measurement,
        reference: &ReferenceSample,
        u_applied: &[f64; CHANNELS],
        u_target: &[f64; CHANNELS],
    ) {
        self.inputs.take_up(blocks.observers_mut());
        let u_applied = self.inputs.observed(u_applied);
        let u_target = self.inputs.observed(u_target);
        for i in 0..CHANNELS {
            let y = measurement.q[i];
            let y_dot = seat_rate(&blocks.observers()[i], measurement, i);
            let r = channel_reference(reference, i);
            let probe = blocks.control(i, &[y, y_dot, 0.0], &r, y);
            let observer = &mut blocks.observers_mut()[i];
            let z3 = observer.b0() * (probe.u - u_target[i]);
            let z3 = if z3.is_finite() {
                z3
            } else {
                observer.state()[2]
            };
            observer.take_over(y, y_dot, u_applied[i], z3);
            self.compensation[i] = z3;
        }
        self.jumps.clear();
    }

    /// One tick ([`Shaping::tick`]), committed only if every input, estimate and output is
    /// finite; a refused step leaves the law as it was.
    pub fn step(
        &mut self,
        blocks: &mut impl AdrcBlocks,
        limits: &OutputLimits,
        measurement: &Measurement,
        reference: &ReferenceSample,
        u_applied: &[f64; CHANNELS],
    ) -> Result<ControlOutput, NonFiniteInput> {
        check_inputs(measurement, reference, u_applied)?;
        // What a tick changes, to put back when its result is refused. Copying only this (the
        // couplings stay out) instead of the whole law twice per tick keeps FSMADRC's step
        // under 1 us.
        let saved = (*blocks.observers(), self.compensation, self.jumps);
        let result = self.tick(blocks, limits, measurement, reference, u_applied);
        match result {
            Ok(_) => {
                self.inputs.step_taken();
                self.jumps.step_taken();
            }
            Err(_) => {
                *blocks.observers_mut() = saved.0;
                (self.compensation, self.jumps) = (saved.1, saved.2);
            }
        }
        result
    }

    /// One tick, in this order:
    ///
    /// 1. decoupling in: the input applied over the last period as the observers model it,
    ///    through the coupling it was commanded under (`M^-1 u`; the force itself unless
    ///    decoupled);
    /// 2. the paper's observers (eq. 26-29): corrected on fresh samples, predicted through
    ///    held ones ([`observe`]);
    /// 3. jump smoothing: the part of a position estimate's jump the sensors' noise does not
    ///    explain held back from the laws ([`JumpSmoothing`]);
    /// 4. compensation filter: the disturbance estimate the laws cancel, `z3` low-passed;
    /// 5. the input gains `b0` of this step's configuration, for the laws;
    /// 6. each channel's law (eq. 30-33) on the estimate as shaped ([`AdrcBlocks::control`]);
    /// 7. decoupling out: the laws' accelerations as forces through the coupling at this
    ///    configuration (`u = M a`);
    /// 8. command filter: from the applied command towards the law's by its share of the gap;
    /// 9. the output limits.
    fn tick(
        &mut self,
        blocks: &mut impl AdrcBlocks,
        limits: &OutputLimits,
        measurement: &Measurement,
        reference: &ReferenceSample,
        u_applied: &[f64; CHANNELS],
    ) -> Result<ControlOutput, NonFiniteInput> {
        let observed_input = self.inputs.observed(u_applied);
        let observed = observe(blocks.observers_mut(), measurement, &observed_input);
        let mut shaped = self
            .jumps
            .step_all(&observed, measurement.periods, &reference.pos);
        for (i, z) in shaped.iter_mut().enumerate() {
            let compensation = &mut self.compensation[i];
            *compensation = low_pass_step(*compensation, z[2], self.compensation_gain[i]);
            z[2] = *compensation;
        }
        self.inputs.switch_b0(blocks.observers_mut());
        let mut out = ControlOutput::default();
        let mut law_u = [0.0; CHANNELS];
        for (i, z) in shaped.iter().enumerate() {
            let r = channel_reference(reference, i);
            let law = blocks.control(i, z, &r, measurement.q[i]);
            (law_u[i], out.diagnostics.k[i]) = (law.u, law.k);
        }
        let force = self.inputs.force(&law_u);
        for (i, u) in out.u.iter_mut().enumerate() {
            let commanded = low_pass_step(u_applied[i], force[i], self.command_gain[i]);
            *u = limits.clamp(i, commanded);
        }
        let d = &mut out.diagnostics;
        for (i, observer) in blocks.observers().iter().enumerate() {
            [d.z1[i], d.z2[i], d.z3[i]] = observed.z[i];
            d.w_o[i] = observer.bandwidth();
        }
        check_result("observer estimate z1", &d.z1)?;
        check_result("observer estimate z2", &d.z2)?;
        check_result("observer estimate z3", &d.z3)?;
        check_result("control output", &out.u)?;
        Ok(out)
    }
}

/// The [`crate::Controller`] of an ADRC law `$law` whose fields `shaping`, `blocks` and
/// `limits` are its [`Shaping`], its [`AdrcBlocks`] and its [`OutputLimits`]: every call is the
/// shaping stage's on the blocks.
macro_rules! adrc_controller {
    ($law:ty, $kind:expr) => {
        impl $crate::Controller for $law {
            fn name(&self) -> &'static str {
                $kind.name()
            }

            fn set_input_gains(&mut self, b0: &[f64; $crate::CHANNELS]) {
                self.shaping.set_input_gains(b0);
            }

            fn set_input_coupling(&mut self, coupling: &$crate::InputCoupling) {
                self.shaping.set_input_coupling(coupling);
            }

            fn reset(
                &mut self,
                measurement: &$crate::Measurement,
                u_prev: &[f64; $crate::CHANNELS],
            ) {
                self.shaping.reset(&mut self.blocks, measurement, u_prev);
            }

            fn resume(
                &mut self,
                measurement: &$crate::Measurement,
                u_applied: &[f64; $crate::CHANNELS],
            ) {
                self.shaping
                    .resume(&mut self.blocks, measurement, u_applied);
            }

            fn take_over(
                &mut self,
                measurement: &$crate::Measurement,
                reference: &$crate::reference::ReferenceSample,
                u_applied: &[f64; $crate::CHANNELS],
                u_target: &[f64; $crate::CHANNELS],
            ) {
                self.shaping.take_over(
                    &mut self.blocks,
                    measurement,
                    reference,
                    u_applied,
                    u_target,
                );
            }

            fn step(
                &mut self,
                measurement: &$crate::Measurement,
                reference: &$crate::reference::ReferenceSample,
                u_applied: &[f64; $crate::CHANNELS],
            ) -> Result<$crate::ControlOutput, $crate::NonFiniteInput> {
                self.shaping.step(
                    &mut self.blocks,
                    &self.limits,
                    measurement,
                    reference,
                    u_applied,
                )
            }
        }
    };
}

pub(crate) use adrc_controller;

/// Blocks for the tests of the shaping stage: LESOs (or the observers given) under a PD law
/// that cancels the compensation it is handed, `u = (-p z1 - d z2 - z3) / b0`, recording
/// channel 0's input to the law.
#[cfg(test)]
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct PdBlocks {
    pub observers: [Observer; CHANNELS],
    pub gains: (f64, f64),
    /// The law retunes every observer to this bandwidth and gives a NaN on channel 6.
    pub failing: Option<f64>,
    /// Channel 0's last estimate as handed to the law, and its output.
    pub seen: ([f64; 3], f64),
}

#[cfg(test)]
impl PdBlocks {
    pub fn new(observers: [Observer; CHANNELS], gains: (f64, f64)) -> Self {
        Self {
            observers,
            gains,
            failing: None,
            seen: ([0.0; 3], 0.0),
        }
    }
}

#[cfg(test)]
impl AdrcBlocks for PdBlocks {
    fn observers(&self) -> &[Observer; CHANNELS] {
        &self.observers
    }

    fn observers_mut(&mut self) -> &mut [Observer; CHANNELS] {
        &mut self.observers
    }

    fn control(&mut self, i: usize, z: &[f64; 3], _: &ChannelReference, _: f64) -> LawOutput {
        let observer = &mut self.observers[i];
        let mut u = (-self.gains.0 * z[0] - self.gains.1 * z[1] - z[2]) / observer.b0();
        if let Some(w_o) = self.failing {
            observer.set_bandwidth(w_o);
            u = if i == 6 { f64::NAN } else { 0.0 };
        }
        if i == 0 {
            self.seen = (*z, u);
        }
        LawOutput { u, k: 1.0 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fsmadrc::Leso;

    fn leso_blocks() -> PdBlocks {
        PdBlocks::new(
            [Observer::Leso(Leso::new(300.0, 0.5, 1e-3)); CHANNELS],
            (1.0, 0.0),
        )
    }

    #[test]
    fn a_step_refused_for_its_result_leaves_the_law_as_it_was() {
        let limits = OutputLimits::new([100.0; CHANNELS]).unwrap();
        let mut shaping = Shaping::new(&ShapingGains::pass_through());
        let mut blocks = leso_blocks();
        let mut q = [0.0; CHANNELS];
        let reference = ReferenceSample::default();
        shaping.reset(
            &mut blocks,
            &Measurement::next(q, [0.0; CHANNELS]),
            &[0.0; CHANNELS],
        );
        let step = |shaping: &mut Shaping, blocks: &mut PdBlocks, q| {
            let measurement = Measurement::next(q, [0.0; CHANNELS]);
            shaping.step(blocks, &limits, &measurement, &reference, &[1.0; CHANNELS])
        };
        for k in 1..20 {
            q[4] = 1e-3 * k as f64;
            step(&mut shaping, &mut blocks, q).expect("finite");
        }
        let before = (shaping.clone(), blocks.clone());
        // The law retunes every observer and then gives a non-finite force on channel 6.
        blocks.failing = Some(50.0);
        q[4] = 0.05;
        assert!(step(&mut shaping, &mut blocks, q).is_err());
        blocks.failing = None;
        blocks.seen = before.1.seen;
        assert_eq!((&shaping, &blocks), (&before.0, &before.1));
        // And it steps on from there as if the refused step had not happened.
        let (mut twin_shaping, mut twin_blocks) = before;
        let a = step(&mut shaping, &mut blocks, q).unwrap();
        let b = step(&mut twin_shaping, &mut twin_blocks, q).unwrap();
        assert_eq!(a.u, b.u);
        assert_eq!((shaping, blocks), (twin_shaping, twin_blocks));
    }

    fn smoothing() -> JumpSmoothing {
        JumpSmoothing::new(1.0, 1e-3, [0.01; CHANNELS], [0.15; CHANNELS])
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
        jumps.restart();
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
