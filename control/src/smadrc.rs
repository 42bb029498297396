//! FSMADRC on the vehicle's nine channels: the paper's blocks ([`fsmadrc::Fsmadrc`]) inside the
//! ADRC family's shaping stage (`adrc`); and SMADRC (eq. 26-33), the same law with
//! fixed `k` and `w_o`.

use fsmadrc::{ChannelReference, Estimator, FuzzyTuner, Leso, SlidingSurface};

use crate::adrc::{adrc_controller, AdrcBlocks, LawOutput, Shaping, ShapingGains};
use crate::config::{ControllerKind, FsmadrcGains, SmadrcGains};
use crate::observer::Observer;
use crate::sensing::AdrcSuite;
use crate::{OutputLimits, CHANNELS};

/// The paper's controller.
///
/// Each tick and channel: the observer is corrected with the measurement and the applied
/// input, using the bandwidth chosen last tick; the tuner reads `e = r - y` (measured) and
/// `e_dot = r' - z2` (the ADRC family measures position only) and chooses `k`, used at once by
/// the sliding-mode law, and `w_o`, used from the next correction on.
#[derive(Debug, Clone, PartialEq)]
pub struct Fsmadrc {
    shaping: Shaping,
    blocks: FsmadrcBlocks,
    limits: OutputLimits,
}

/// The paper's blocks, and what the tuner reads.
#[derive(Debug, Clone, PartialEq)]
struct FsmadrcBlocks {
    paper: fsmadrc::Fsmadrc<CHANNELS, Observer>,
    /// The tuner reads the position error from the estimate `z1` instead of the measured `y`
    /// (under a sensor suite, where `y` is a noisy, held, old sample).
    tuner_reads_estimate: bool,
}

impl AdrcBlocks for FsmadrcBlocks {
    fn observers(&self) -> &[Observer; CHANNELS] {
        self.paper.observers()
    }

    fn observers_mut(&mut self) -> &mut [Observer; CHANNELS] {
        self.paper.observers_mut()
    }

    /// The observers start at the tuner's resting bandwidths.
    fn reset(&mut self, q: &[f64; CHANNELS], u_prev: &[f64; CHANNELS]) {
        self.paper.reset(q, u_prev);
    }

    fn control(&mut self, i: usize, z: &[f64; 3], r: &ChannelReference, y: f64) -> LawOutput {
        let position = if self.tuner_reads_estimate { z[0] } else { y };
        let out = self.paper.control(i, z, r, position);
        LawOutput { u: out.u, k: out.k }
    }
}

impl Fsmadrc {
    /// `gains`, `b0` and `h` as checked by the config; `limits` the effective output limits.
    /// Until the tuner has seen an error, the observers run at the bandwidth it gives on the
    /// reference.
    pub fn new(gains: &FsmadrcGains, b0: &[f64; CHANNELS], h: f64, limits: OutputLimits) -> Self {
        let paper = fsmadrc::Fsmadrc::with_observers(&ranges(gains), &gains.c, |i, w_o| {
            Observer::Leso(Leso::new(w_o, b0[i], h))
        });
        Self {
            shaping: Shaping::new(&ShapingGains::pass_through()),
            blocks: FsmadrcBlocks {
                paper,
                tuner_reads_estimate: false,
            },
            limits,
        }
    }

    /// The law under a sensor suite, from its design ([`crate::sensing::adrc_suite`], sized
    /// at [`Fsmadrc::resting_loop`]): the suite's observers and shaping, `c` and the tuner's
    /// `k` scaled alike by its bandwidth factors.
    ///
    /// The tuner then reads the position error from the estimate: a 5 cm fix held for
    /// 250 ms while the reference moves makes `r - y` a noisy sawtooth, and the tuner's
    /// "large error, low gains" rule follows it.
    pub(crate) fn with_suite(
        gains: &FsmadrcGains,
        suite: &AdrcSuite,
        limits: OutputLimits,
    ) -> Self {
        let c = std::array::from_fn(|i| gains.c[i] * suite.bandwidth_scale[i]);
        let paper = fsmadrc::Fsmadrc::with_observers(&ranges(gains), &c, |i, _| suite.observers[i])
            .with_gain_scale(suite.bandwidth_scale);
        Self {
            shaping: Shaping::new(&suite.shaping),
            blocks: FsmadrcBlocks {
                paper,
                tuner_reads_estimate: true,
            },
            limits,
        }
    }

    /// Per channel the `k` and `w_o` (1/s, rad/s) the law reports on the reference (its
    /// tuner's resting output, `k` with the suite's scale): what its telemetry's `k` and `w_o`
    /// sit at while the tuner idles.
    pub fn resting_diagnostics(&self) -> ([f64; CHANNELS], [f64; CHANNELS]) {
        let resting = self.blocks.paper.resting_outputs();
        (resting.map(|g| g.k), resting.map(|g| g.w_o))
    }

    /// Per channel the tuner's resting `w_o` (rad/s) and the law's gains `(k c, k + c)` on the
    /// position and rate errors at the resting `k`, where the law sits at the small errors a
    /// sensor suite's design is about.
    pub(crate) fn resting_loop(gains: &FsmadrcGains) -> ([f64; CHANNELS], [(f64, f64); CHANNELS]) {
        let resting = ranges(gains).map(|r| FuzzyTuner::new(&r).resting());
        let loop_gains =
            std::array::from_fn(|i| SlidingSurface::new(gains.c[i]).loop_gains(resting[i].k));
        (resting.map(|g| g.w_o), loop_gains)
    }
}

/// Every channel's tuner ranges.
fn ranges(gains: &FsmadrcGains) -> [fsmadrc::TunerRanges; CHANNELS] {
    std::array::from_fn(|i| gains.ranges(i))
}

adrc_controller!(Fsmadrc, ControllerKind::Fsmadrc);

/// SMADRC with fixed `k` and `w_o` per channel (ablation of the tuner).
#[derive(Debug, Clone, PartialEq)]
pub struct Smadrc {
    shaping: Shaping,
    blocks: SmadrcBlocks,
    limits: OutputLimits,
}

#[derive(Debug, Clone, PartialEq)]
struct SmadrcBlocks {
    observers: [Observer; CHANNELS],
    surfaces: [SlidingSurface; CHANNELS],
    k: [f64; CHANNELS],
}

impl AdrcBlocks for SmadrcBlocks {
    fn observers(&self) -> &[Observer; CHANNELS] {
        &self.observers
    }

    fn observers_mut(&mut self) -> &mut [Observer; CHANNELS] {
        &mut self.observers
    }

    fn control(&mut self, i: usize, z: &[f64; 3], r: &ChannelReference, _: f64) -> LawOutput {
        LawOutput {
            u: self.surfaces[i].control(self.k[i], self.observers[i].b0(), z, r),
            k: self.k[i],
        }
    }
}

impl Smadrc {
    pub fn new(gains: &SmadrcGains, b0: &[f64; CHANNELS], h: f64, limits: OutputLimits) -> Self {
        let observers = std::array::from_fn(|i| Observer::Leso(Leso::new(gains.w_o[i], b0[i], h)));
        Self::build(gains, observers, &ShapingGains::pass_through(), limits)
    }

    /// The law under a sensor suite, from its design ([`crate::sensing::adrc_suite`], sized at
    /// [`Smadrc::loop_gains`]): the suite's observers and shaping, `k` and `c` scaled alike by
    /// its bandwidth factors.
    pub(crate) fn with_suite(gains: &SmadrcGains, suite: &AdrcSuite, limits: OutputLimits) -> Self {
        let a = &suite.bandwidth_scale;
        let scaled = SmadrcGains {
            c: std::array::from_fn(|i| gains.c[i] * a[i]),
            k: std::array::from_fn(|i| gains.k[i] * a[i]),
            w_o: gains.w_o,
        };
        Self::build(&scaled, suite.observers, &suite.shaping, limits)
    }

    fn build(
        gains: &SmadrcGains,
        observers: [Observer; CHANNELS],
        shaping: &ShapingGains,
        limits: OutputLimits,
    ) -> Self {
        Self {
            shaping: Shaping::new(shaping),
            blocks: SmadrcBlocks {
                observers,
                surfaces: gains.c.map(SlidingSurface::new),
                k: gains.k,
            },
            limits,
        }
    }

    /// The law's gains `(k c, k + c)` on the position and rate errors, per channel.
    pub(crate) fn loop_gains(gains: &SmadrcGains) -> [(f64, f64); CHANNELS] {
        std::array::from_fn(|i| SlidingSurface::new(gains.c[i]).loop_gains(gains.k[i]))
    }
}

adrc_controller!(Smadrc, ControllerKind::Smadrc);
