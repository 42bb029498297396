//! LADRC (Gao 2003): PD on the observer estimates with disturbance cancellation; the ablation
//! that replaces the sliding-mode law by the linear one.

use crate::CHANNELS;

use super::adrc::{InputCoupling, LawOutput, ObserverBank};
use super::config::{ControllerKind, LadrcGains};
use super::leso::Leso;
use super::{ControlOutput, Controller, Measurement, NonFiniteInput, OutputLimits};
use crate::reference::{ChannelSample, ReferenceSample};

/// `u = (kp (y_d - z1) + kd (y_d' - z2) + y_d'' - z3) / b0`, `kp = w_c^2`, `kd = 2 w_c`: a
/// double closed-loop pole at `-w_c` once the observer has converged.
#[derive(Debug, Clone, PartialEq)]
pub struct Ladrc {
    observers: ObserverBank,
    kp: [f64; CHANNELS],
    kd: [f64; CHANNELS],
    limits: OutputLimits,
}

impl Ladrc {
    pub fn new(gains: &LadrcGains, b0: &[f64; CHANNELS], h: f64, limits: OutputLimits) -> Self {
        Self {
            observers: ObserverBank::new(&gains.w_o, b0, h),
            kp: gains.w_c.map(|w| w * w),
            kd: gains.w_c.map(|w| 2.0 * w),
            limits,
        }
    }

    /// Adapts the observers to a sensor suite ([`crate::sensing`]).
    ///
    /// The position bound uses the law's own gain on the position error, `kp / b0 = w_c^2 / b0`.
    /// Under the Kalman correction `w_c` is scaled to the policy's command-variation budget.
    pub fn apply_sensing(&mut self, sensing: &crate::sensing::Sensing) {
        let loop_gains = std::array::from_fn(|i| (self.kp[i], self.kd[i]));
        let scale = self
            .observers
            .apply_sensing_for_law(sensing, &self.limits, &loop_gains);
        for ((kp, kd), a) in self.kp.iter_mut().zip(&mut self.kd).zip(scale) {
            *kp *= a * a;
            *kd *= a;
        }
    }
}

impl Controller for Ladrc {
    fn name(&self) -> &'static str {
        ControllerKind::Ladrc.name()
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
        let law = ladrc_law(&self.kp, &self.kd);
        self.observers
            .take_over(measurement, reference, u_applied, u_target, law);
    }

    fn step(
        &mut self,
        measurement: &Measurement,
        reference: &ReferenceSample,
        u_applied: &[f64; CHANNELS],
    ) -> Result<ControlOutput, NonFiniteInput> {
        let law = ladrc_law(&self.kp, &self.kd);
        self.observers
            .step(&self.limits, measurement, reference, u_applied, law)
    }
}

/// LADRC's law for one channel.
fn ladrc_law<'a>(
    kp: &'a [f64; CHANNELS],
    kd: &'a [f64; CHANNELS],
) -> impl FnMut(usize, &mut Leso, &[f64; 3], &ChannelSample, f64) -> LawOutput + 'a {
    |i, leso, z, r, _| {
        let u0 = kp[i] * (r.pos - z[0]) + kd[i] * (r.vel - z[1]) + r.acc;
        LawOutput {
            u: (u0 - z[2]) / leso.b0(),
            k: 0.0,
        }
    }
}
