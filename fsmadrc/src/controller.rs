//! FSMADRC: the paper's blocks wired together for `N` channels (section 3.2, Fig. 4).
//!
//! Each tick and channel: the observer is corrected with the measurement and the applied
//! input, using the bandwidth chosen last tick (eq. 26-29); the tuner reads `e = r - y` and
//! `e_dot = r' - z2` and chooses `k` (Tables 2 and 3), used at once by the sliding-mode law
//! (eq. 30-33), and `w_o`, used from the next correction on.

use crate::leso::{Estimator, Leso};
use crate::sliding::{ChannelReference, SlidingSurface};
use crate::tuner::{FuzzyTuner, TunedGains, TunerRanges};

/// What the law gave one channel: the input before limits and the gains it chose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChannelOutput {
    /// The input `u` (eq. 33), in the units `b0` maps to the channel's acceleration.
    pub u: f64,
    /// The sliding gain used, 1/s.
    pub k: f64,
    /// The observer bandwidth from the next correction on, rad/s.
    pub w_o: f64,
}

/// One tick's inputs and gains, per channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command<const N: usize> {
    /// The inputs before limits; clamp them to the actuators and feed back what was applied.
    pub u: [f64; N],
    /// The sliding gains used, 1/s.
    pub k: [f64; N],
    /// The observer bandwidths from the next correction on, rad/s.
    pub w_o: [f64; N],
}

/// The paper's controller over `N` independent channels, each `y'' = b0 u + xi` (eq. 23),
/// observed by an [`Estimator`] (the paper's [`Leso`] unless given another).
///
/// No allocation, no I/O, no checks: non-finite inputs give non-finite outputs, which the
/// caller refuses (and then puts back a copy of the state from before the step).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fsmadrc<const N: usize, E = Leso> {
    observers: [E; N],
    surfaces: [SlidingSurface; N],
    tuners: [FuzzyTuner; N],
    /// Factor on the tuner's `k` per channel (1 in the paper).
    k_scale: [f64; N],
}

impl<const N: usize> Fsmadrc<N, Leso> {
    /// The paper's controller: per channel the tuner's ranges, the surface's slope `c` (1/s),
    /// the nominal input gain `b0`, all finite and positive, and the sample period `h` (s).
    pub fn new(ranges: &[TunerRanges; N], c: &[f64; N], b0: &[f64; N], h: f64) -> Self {
        Self::with_observers(ranges, c, |i, w_o| Leso::new(w_o, b0[i], h))
    }
}

impl<const N: usize, E: Estimator> Fsmadrc<N, E> {
    /// The controller with observers built by `observer(i, w_o)`, `w_o` the bandwidth the
    /// tuner gives channel `i` on the reference (`e = e_dot = 0`), which the observers run at
    /// until the tuner has seen an error.
    pub fn with_observers(
        ranges: &[TunerRanges; N],
        c: &[f64; N],
        mut observer: impl FnMut(usize, f64) -> E,
    ) -> Self {
        let tuners: [FuzzyTuner; N] = std::array::from_fn(|i| FuzzyTuner::new(&ranges[i]));
        Self {
            observers: std::array::from_fn(|i| observer(i, tuners[i].resting().w_o)),
            surfaces: c.map(SlidingSurface::new),
            tuners,
            k_scale: [1.0; N],
        }
    }

    /// Scales the tuner's `k` per channel (1 in the paper). With each `c` scaled by the same
    /// factor, both poles of the sliding law move alike: the loop slows without changing shape.
    pub fn with_gain_scale(mut self, k_scale: [f64; N]) -> Self {
        self.k_scale = k_scale;
        self
    }

    /// The tuner's gains on the reference (`e = e_dot = 0`), per channel.
    pub fn resting_gains(&self) -> [TunedGains; N] {
        self.tuners.map(|t| t.resting())
    }

    /// The gains the law uses on the reference, as [`Fsmadrc::control`] reports them: the
    /// resting `k` times the gain scale, and the resting `w_o`.
    pub fn resting_outputs(&self) -> [TunedGains; N] {
        std::array::from_fn(|i| {
            let resting = self.tuners[i].resting();
            TunedGains {
                k: resting.k * self.k_scale[i],
                ..resting
            }
        })
    }

    pub fn observers(&self) -> &[E; N] {
        &self.observers
    }

    pub fn observers_mut(&mut self) -> &mut [E; N] {
        &mut self.observers
    }

    pub fn surfaces(&self) -> &[SlidingSurface; N] {
        &self.surfaces
    }

    /// Bumpless start from the measured positions `y` and the inputs applied last (see
    /// [`Estimator::reset`]), the observers back at their resting bandwidths.
    pub fn reset(&mut self, y: &[f64; N], u_prev: &[f64; N]) {
        for (i, observer) in self.observers.iter_mut().enumerate() {
            observer.reset(y[i], u_prev[i]);
        }
        for (observer, tuner) in self.observers.iter_mut().zip(&self.tuners) {
            observer.set_bandwidth(tuner.resting().w_o);
        }
    }

    /// Channel `i`'s law (`i < N`) on the estimate `z` (normally the observer's state): the
    /// tuner reads `e = r - position` (`position` the measured `y` in the paper) and
    /// `e_dot = r' - z2`; the sliding law (eq. 33) uses its `k` at once, the observer its `w_o`
    /// from the next correction on.
    pub fn control(
        &mut self,
        i: usize,
        z: &[f64; 3],
        reference: &ChannelReference,
        position: f64,
    ) -> ChannelOutput {
        let gains = self.tuners[i].tune(reference.pos - position, reference.vel - z[1]);
        let k = gains.k * self.k_scale[i];
        let observer = &mut self.observers[i];
        let u = self.surfaces[i].control(k, observer.b0(), z, reference);
        observer.set_bandwidth(gains.w_o);
        ChannelOutput {
            u,
            k,
            w_o: gains.w_o,
        }
    }

    /// One tick one period after the last: every observer corrected with its channel's
    /// measured `y` and the input actually applied over the last period (after the actuators'
    /// limits), then the law on the fresh estimate.
    pub fn step(
        &mut self,
        y: &[f64; N],
        reference: &[ChannelReference; N],
        u_applied: &[f64; N],
    ) -> Command<N> {
        let mut command = Command {
            u: [0.0; N],
            k: [0.0; N],
            w_o: [0.0; N],
        };
        for i in 0..N {
            let z = self.observers[i].update(y[i], u_applied[i], 1);
            let out = self.control(i, &z, &reference[i], y[i]);
            (command.u[i], command.k[i], command.w_o[i]) = (out.u, out.k, out.w_o);
        }
        command
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const H: f64 = 1e-3;

    #[test]
    fn a_plant_at_rest_on_its_reference_keeps_the_held_input() {
        // y'' = b0 u + xi with xi = -b0 u_hold: the held input balances the disturbance.
        let (b0, u_hold) = ([0.5, 2.0], [3.0, -1.0]);
        let mut controller = Fsmadrc::<2>::new(&[TunerRanges::default(); 2], &[10.0; 2], &b0, H);
        controller.reset(&[0.2, -0.1], &u_hold);
        let reference = [
            ChannelReference {
                pos: 0.2,
                ..Default::default()
            },
            ChannelReference {
                pos: -0.1,
                ..Default::default()
            },
        ];
        let command = controller.step(&[0.2, -0.1], &reference, &u_hold);
        for (u, hold) in command.u.iter().zip(u_hold) {
            assert!((u - hold).abs() < 1e-12, "{u} {hold}");
        }
        let resting = controller.resting_gains()[0];
        assert_eq!((command.k[0], command.w_o[0]), (resting.k, resting.w_o));
    }

    #[test]
    fn the_gain_scale_multiplies_the_tuners_k() {
        let ranges = [TunerRanges::default()];
        let mut plain = Fsmadrc::<1>::new(&ranges, &[10.0], &[1.0], H);
        let mut slowed = plain.with_gain_scale([0.5]);
        let reference = ChannelReference {
            pos: 0.1,
            ..Default::default()
        };
        let z = [0.0; 3];
        let (a, b) = (
            plain.control(0, &z, &reference, 0.0),
            slowed.control(0, &z, &reference, 0.0),
        );
        assert_eq!(b.k, 0.5 * a.k);
        assert_eq!(a.w_o, b.w_o);
        assert_eq!(plain.observers()[0].bandwidth(), a.w_o);
    }
}
