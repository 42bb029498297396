//! LADRC (Gao 2003): PD on the observer estimates with disturbance cancellation; the ablation
//! that replaces the sliding-mode law by the linear one.

use fsmadrc::{ChannelReference, Estimator, Leso};

use crate::adrc::{adrc_controller, AdrcBlocks, LawOutput, Shaping, ShapingGains};
use crate::config::{ControllerKind, LadrcGains};
use crate::observer::Observer;
use crate::sensing::AdrcSuite;
use crate::{OutputLimits, CHANNELS};

/// `u = (kp (y_d - z1) + kd (y_d' - z2) + y_d'' - z3) / b0`, `kp = w_c^2`, `kd = 2 w_c`: a
/// double closed-loop pole at `-w_c` once the observer has converged.
#[derive(Debug, Clone, PartialEq)]
pub struct Ladrc {
    shaping: Shaping,
    blocks: LadrcBlocks,
    limits: OutputLimits,
}

#[derive(Debug, Clone, PartialEq)]
struct LadrcBlocks {
    observers: [Observer; CHANNELS],
    kp: [f64; CHANNELS],
    kd: [f64; CHANNELS],
}

impl AdrcBlocks for LadrcBlocks {
    fn observers(&self) -> &[Observer; CHANNELS] {
        &self.observers
    }

    fn observers_mut(&mut self) -> &mut [Observer; CHANNELS] {
        &mut self.observers
    }

    fn control(&mut self, i: usize, z: &[f64; 3], r: &ChannelReference, _: f64) -> LawOutput {
        let u0 = self.kp[i] * (r.pos - z[0]) + self.kd[i] * (r.vel - z[1]) + r.acc;
        LawOutput {
            u: (u0 - z[2]) / self.observers[i].b0(),
            k: 0.0,
        }
    }
}

impl Ladrc {
    pub fn new(gains: &LadrcGains, b0: &[f64; CHANNELS], h: f64, limits: OutputLimits) -> Self {
        let [kp, kd] = Self::loop_gains(gains);
        Self {
            shaping: Shaping::new(&ShapingGains::pass_through()),
            blocks: LadrcBlocks {
                observers: std::array::from_fn(|i| {
                    Observer::Leso(Leso::new(gains.w_o[i], b0[i], h))
                }),
                kp,
                kd,
            },
            limits,
        }
    }

    /// The law under a sensor suite, from its design ([`crate::sensing::adrc_suite`], sized at
    /// [`Ladrc::loop_gains`]): the suite's observers and shaping, `w_c` scaled by its bandwidth
    /// factors.
    pub(crate) fn with_suite(gains: &LadrcGains, suite: &AdrcSuite, limits: OutputLimits) -> Self {
        let [kp, kd] = Self::loop_gains(gains);
        let a = &suite.bandwidth_scale;
        Self {
            shaping: Shaping::new(&suite.shaping),
            blocks: LadrcBlocks {
                observers: suite.observers,
                kp: std::array::from_fn(|i| kp[i] * (a[i] * a[i])),
                kd: std::array::from_fn(|i| kd[i] * a[i]),
            },
            limits,
        }
    }

    /// The law's gains on the position and rate errors, `[w_c^2, 2 w_c]` per channel.
    pub(crate) fn loop_gains(gains: &LadrcGains) -> [[f64; CHANNELS]; 2] {
        [gains.w_c.map(|w| w * w), gains.w_c.map(|w| 2.0 * w)]
    }
}

adrc_controller!(Ladrc, ControllerKind::Ladrc);
