//! The sliding surface and the SMADRC law of one channel (paper eq. 30-33).
//!
//! With the observer's estimates in place of the unmeasured rate and disturbance, the law
//! makes `s' = -k s` on the surface `s = c e + e'`, so the tracking error decays with the two
//! poles `-c` and `-k`; the paper's Theorem 1 needs `k > 1/2` for its bound.
//!
//! The paper's law has no switching term: its reaching law is the proportional `s' = -k s`, with
//! no `-eta sign(s)`, so nothing chatters by design and the "sliding mode" reaches the surface
//! only asymptotically. Robustness comes from the observer cancelling `z3`, not from a
//! discontinuity; this implementation adds none either.

/// The SMC parameter `c` of every channel in the paper's simulations (section 5), 1/s.
pub const DEFAULT_SURFACE_SLOPE: f64 = 10.0;

/// The reference of one channel at one sample: `y_d` (m, rad), `y_d'` (m/s, rad/s) and
/// `y_d''` (m/s^2, rad/s^2).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ChannelReference {
    pub pos: f64,
    pub vel: f64,
    pub acc: f64,
}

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
    pub fn value(&self, z: &[f64; 3], reference: &ChannelReference) -> f64 {
        let e = z[0] - reference.pos;
        let e_dot = z[1] - reference.vel;
        self.c * e + e_dot
    }

    /// The SMADRC input `u = (-k s + y_d'' - c e' - z3) / b0` (eq. 33), before limits.
    pub fn control(&self, k: f64, b0: f64, z: &[f64; 3], reference: &ChannelReference) -> f64 {
        let s = self.value(z, reference);
        let e_dot = z[1] - reference.vel;
        (-k * s + reference.acc - self.c * e_dot - z[2]) / b0
    }

    /// The law's gains on the position and the rate errors, `(k c, k + c)`: `s' = -k s` on
    /// `s = c e + e'` is `e'' = -k c e - (k + c) e'` once the observer has converged.
    pub fn loop_gains(&self, k: f64) -> (f64, f64) {
        (k * self.c, k + self.c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn on_the_converged_estimate_the_law_gives_the_error_poles_minus_c_and_minus_k() {
        // y'' = b0 u + xi with z = [y, y', xi] exact: y'' - y_d'' = -k c e - (k + c) e'.
        let (c, k, b0, xi) = (10.0, 4.0, 0.5, 3.0);
        let surface = SlidingSurface::new(c);
        let reference = ChannelReference {
            pos: 1.0,
            vel: 0.2,
            acc: -0.3,
        };
        let (y, y_dot) = (1.1, 0.5);
        let u = surface.control(k, b0, &[y, y_dot, xi], &reference);
        let error_acceleration = b0 * u + xi - reference.acc;
        let (p, d) = surface.loop_gains(k);
        let expected = -p * (y - reference.pos) - d * (y_dot - reference.vel);
        assert!((error_acceleration - expected).abs() < 1e-12);
        assert_eq!((p, d), (40.0, 14.0));
    }

    #[test]
    fn on_the_reference_the_law_only_cancels_the_disturbance() {
        let surface = SlidingSurface::default();
        let reference = ChannelReference {
            pos: 0.3,
            vel: 0.0,
            acc: 0.0,
        };
        assert_eq!(surface.value(&[0.3, 0.0, 2.0], &reference), 0.0);
        assert_eq!(
            surface.control(7.0, 2.0, &[0.3, 0.0, 2.0], &reference),
            -1.0
        );
    }
}
