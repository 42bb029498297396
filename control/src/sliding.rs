//! The sliding surface and the SMADRC law of one channel (paper eq. 32-33).
//!
//! With the observer's estimates in place of the unmeasured rate and disturbance, the law
//! makes `s' = -k s` on the surface `s = c e + e'`, so the tracking error decays with the two
//! poles `-c` and `-k`; the paper's Theorem 1 needs `k > 1/2` for its bound, which the config
//! enforces.
//!
//! The paper's law has no switching term: its reaching law is the proportional `s' = -k s`, with
//! no `-eta sign(s)`, so nothing chatters by design and the "sliding mode" reaches the surface
//! only asymptotically. Robustness comes from the observer cancelling `z3`, not from a
//! discontinuity; this implementation adds none either.

use crate::reference::ChannelSample;

/// The SMC parameter `c` of every channel in the paper's simulations (section 5), 1/s.
pub const DEFAULT_SURFACE_SLOPE: f64 = 10.0;

/// `s = c e + e'` with `e = z1 - y_d` and `e' = z2 - y_d'` (eq. 32).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlidingSurface {
    /// Slope `c` (1/s), positive.
    pub c: f64,
}

impl Default for SlidingSurface {
    fn default() -> Self {
        Self {
            c: DEFAULT_SURFACE_SLOPE,
        }
    }
}

impl SlidingSurface {
    pub fn new(c: f64) -> Self {
        Self { c }
    }

    /// `s` from the observer state `z` and the reference (eq. 32).
    pub fn value(&self, z: &[f64; 3], reference: &ChannelSample) -> f64 {
        let e = z[0] - reference.pos;
        let e_dot = z[1] - reference.vel;
        self.c * e + e_dot
    }

    /// The SMADRC input `u = (-k s + y_d'' - c e' - z3) / b0` (eq. 33), before limits.
    pub fn control(&self, k: f64, b0: f64, z: &[f64; 3], reference: &ChannelSample) -> f64 {
        let s = self.value(z, reference);
        let e_dot = z[1] - reference.vel;
        (-k * s + reference.acc - self.c * e_dot - z[2]) / b0
    }
}
