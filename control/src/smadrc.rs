//! SMADRC (eq. 26-33) with fixed gains, and FSMADRC: the same law with the fuzzy tuner
//! choosing `k` and `w_o` for each channel every tick (section 3.2, Fig. 4).

use crate::CHANNELS;

use super::adrc::{InputCoupling, LawOutput, ObserverBank};
use super::config::{ControllerKind, FsmadrcGains, SmadrcGains};
use super::leso::Leso;
use super::sliding::SlidingSurface;
use super::tuner::FuzzyTuner;
use super::{ControlOutput, Controller, Measurement, NonFiniteInput, OutputLimits};
use crate::reference::{ChannelSample, ReferenceSample};

/// The paper's controller.
///
/// Each tick and channel: the observer is corrected with the measurement and the applied
/// input, using the bandwidth chosen last tick; the tuner reads `e = r - y` (measured) and
/// `e_dot = r' - z2` (the ADRC family measures position only) and chooses `k`, used at once by
/// the sliding-mode law, and `w_o`, used from the next correction on.
#[derive(Debug, Clone, PartialEq)]
pub struct Fsmadrc {
    observers: ObserverBank,
    surfaces: [SlidingSurface; CHANNELS],
    tuners: [FuzzyTuner; CHANNELS],
    /// Factor on the tuner's `k` (1 unless a sensor suite lowers the law's bandwidth; `c` is
    /// scaled with it).
    k_scale: [f64; CHANNELS],
    /// The tuner reads the position error from the estimate `z1` instead of the measured `y`
    /// (under a sensor suite, where `y` is a noisy, held, old sample).
    tuner_reads_estimate: bool,
    limits: OutputLimits,
}

impl Fsmadrc {
    /// `gains`, `b0` and `h` as checked by the config; `limits` the effective output limits.
    pub fn new(gains: &FsmadrcGains, b0: &[f64; CHANNELS], h: f64, limits: OutputLimits) -> Self {
        let tuners: [FuzzyTuner; CHANNELS] =
            std::array::from_fn(|i| FuzzyTuner::new(&gains.ranges(i)));
        Self {
            observers: ObserverBank::new(&Self::resting_bandwidths(&tuners), b0, h),
            surfaces: gains.c.map(SlidingSurface::new),
            tuners,
            k_scale: [1.0; CHANNELS],
            tuner_reads_estimate: false,
            limits,
        }
    }

    /// Adapts the observers to a sensor suite ([`crate::sensing`]).
    ///
    /// The tuner then reads the position error from the estimate: a 5 cm fix held for
    /// 250 ms while the reference moves makes `r - y` a noisy sawtooth, and the tuner's
    /// "large error, low gains" rule follows it (Task I tracking cost 0.181 reading `y`,
    /// 0.165 reading `z1`; docs/results.md, "Sensing").
    ///
    /// The position bound uses the law's own gain on the position error, `k c / b0` with the
    /// tuner's `k` at rest (where it sits at the small errors the bound is about). Under the
    /// Kalman correction the law's bandwidth is lowered to the policy's command-variation
    /// budget instead: `c` and the tuner's `k` scaled alike, sized at the resting `k`.
    pub fn apply_sensing(&mut self, sensing: &crate::sensing::Sensing) {
        let k_rest: [f64; CHANNELS] = std::array::from_fn(|i| self.tuners[i].tune(0.0, 0.0).k);
        let loop_gains = sliding_loop_gains(&self.surfaces, &k_rest);
        let scale = self
            .observers
            .apply_sensing_for_law(sensing, &self.limits, &loop_gains);
        for ((surface, k_scale), a) in self.surfaces.iter_mut().zip(&mut self.k_scale).zip(scale) {
            surface.c *= a;
            *k_scale = a;
        }
        self.tuner_reads_estimate = true;
    }

    /// Until the tuner has seen an error, the observers run at the bandwidth it gives on the
    /// reference (`e = e_dot = 0`).
    fn resting_bandwidths(tuners: &[FuzzyTuner; CHANNELS]) -> [f64; CHANNELS] {
        tuners.map(|t| t.tune(0.0, 0.0).w_o)
    }
}

impl Controller for Fsmadrc {
    fn name(&self) -> &'static str {
        ControllerKind::Fsmadrc.name()
    }

    fn set_input_gains(&mut self, b0: &[f64; CHANNELS]) {
        self.observers.set_input_gains(b0);
    }

    fn set_input_coupling(&mut self, coupling: &InputCoupling) {
        self.observers.set_input_coupling(coupling);
    }

    fn reset(&mut self, measurement: &Measurement, u_prev: &[f64; CHANNELS]) {
        self.observers.reset(measurement, u_prev);
        self.observers
            .set_bandwidths(&Self::resting_bandwidths(&self.tuners));
    }

    fn resume(&mut self, measurement: &Measurement, u_applied: &[f64; CHANNELS]) {
        self.observers.resume(measurement, u_applied);
    }

    fn take_over(
        &mut self,
        measurement: &Measurement,
        reference: &ReferenceSample,
        u_applied: &[f64; CHANNELS],
        u_target: &[f64; CHANNELS],
    ) {
        let law = fsmadrc_law(
            &self.surfaces,
            &self.tuners,
            &self.k_scale,
            self.tuner_reads_estimate,
        );
        self.observers
            .take_over(measurement, reference, u_applied, u_target, law);
    }

    fn step(
        &mut self,
        measurement: &Measurement,
        reference: &ReferenceSample,
        u_applied: &[f64; CHANNELS],
    ) -> Result<ControlOutput, NonFiniteInput> {
        let law = fsmadrc_law(
            &self.surfaces,
            &self.tuners,
            &self.k_scale,
            self.tuner_reads_estimate,
        );
        self.observers
            .step(&self.limits, measurement, reference, u_applied, law)
    }
}

/// SMADRC with fixed `k` and `w_o` per channel (ablation of the tuner).
#[derive(Debug, Clone, PartialEq)]
pub struct Smadrc {
    observers: ObserverBank,
    surfaces: [SlidingSurface; CHANNELS],
    k: [f64; CHANNELS],
    limits: OutputLimits,
}

impl Smadrc {
    pub fn new(gains: &SmadrcGains, b0: &[f64; CHANNELS], h: f64, limits: OutputLimits) -> Self {
        Self {
            observers: ObserverBank::new(&gains.w_o, b0, h),
            surfaces: gains.c.map(SlidingSurface::new),
            k: gains.k,
            limits,
        }
    }

    /// Adapts the observers to a sensor suite ([`crate::sensing`]).
    ///
    /// The position bound uses the law's own gain on the position error, `k c / b0`. Under the
    /// Kalman correction `k` and `c` are scaled alike to the policy's command-variation budget.
    pub fn apply_sensing(&mut self, sensing: &crate::sensing::Sensing) {
        let loop_gains = sliding_loop_gains(&self.surfaces, &self.k);
        let scale = self
            .observers
            .apply_sensing_for_law(sensing, &self.limits, &loop_gains);
        for ((surface, k), a) in self.surfaces.iter_mut().zip(&mut self.k).zip(scale) {
            surface.c *= a;
            *k *= a;
        }
    }
}

impl Controller for Smadrc {
    fn name(&self) -> &'static str {
        ControllerKind::Smadrc.name()
    }

    fn set_input_gains(&mut self, b0: &[f64; CHANNELS]) {
        self.observers.set_input_gains(b0);
    }

    fn set_input_coupling(&mut self, coupling: &InputCoupling) {
        self.observers.set_input_coupling(coupling);
    }

    fn reset(&mut self, measurement: &Measurement, u_prev: &[f64; CHANNELS]) {
        self.observers.reset(measurement, u_prev);
    }

    fn resume(&mut self, measurement: &Measurement, u_applied: &[f64; CHANNELS]) {
        self.observers.resume(measurement, u_applied);
    }

    fn take_over(
        &mut self,
        measurement: &Measurement,
        reference: &ReferenceSample,
        u_applied: &[f64; CHANNELS],
        u_target: &[f64; CHANNELS],
    ) {
        let law = smadrc_law(&self.surfaces, &self.k);
        self.observers
            .take_over(measurement, reference, u_applied, u_target, law);
    }

    fn step(
        &mut self,
        measurement: &Measurement,
        reference: &ReferenceSample,
        u_applied: &[f64; CHANNELS],
    ) -> Result<ControlOutput, NonFiniteInput> {
        let law = smadrc_law(&self.surfaces, &self.k);
        self.observers
            .step(&self.limits, measurement, reference, u_applied, law)
    }
}

/// The sliding law's gains on the position and rate errors, `(k c, k + c)` per channel (its
/// `s' = -k s` on `s = c e + e'`, eq. 32-33).
fn sliding_loop_gains(
    surfaces: &[SlidingSurface; CHANNELS],
    k: &[f64; CHANNELS],
) -> [(f64, f64); CHANNELS] {
    std::array::from_fn(|i| (k[i] * surfaces[i].c, k[i] + surfaces[i].c))
}

/// FSMADRC's law for one channel: the tuner reads `e = r - y` (`r - z1` when
/// `reads_estimate`) and `e_dot = r' - z2` and chooses `k` (times `k_scale`), used at once,
/// and `w_o`, used from the next correction on.
fn fsmadrc_law<'a>(
    surfaces: &'a [SlidingSurface; CHANNELS],
    tuners: &'a [FuzzyTuner; CHANNELS],
    k_scale: &'a [f64; CHANNELS],
    reads_estimate: bool,
) -> impl FnMut(usize, &mut Leso, &[f64; 3], &ChannelSample, f64) -> LawOutput + 'a {
    move |i, leso, z, r, y| {
        let position = if reads_estimate { z[0] } else { y };
        let gains = tuners[i].tune(r.pos - position, r.vel - z[1]);
        let k = gains.k * k_scale[i];
        let u = surfaces[i].control(k, leso.b0(), z, r);
        leso.set_bandwidth(gains.w_o);
        LawOutput { u, k }
    }
}

/// SMADRC's law for one channel, with its fixed `k`.
fn smadrc_law<'a>(
    surfaces: &'a [SlidingSurface; CHANNELS],
    k: &'a [f64; CHANNELS],
) -> impl FnMut(usize, &mut Leso, &[f64; 3], &ChannelSample, f64) -> LawOutput + 'a {
    |i, leso, z, r, _| LawOutput {
        u: surfaces[i].control(k[i], leso.b0(), z, r),
        k: k[i],
    }
}
