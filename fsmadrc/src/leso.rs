//! The linear extended state observer of one channel (paper eq. 26-29), discretised exactly.
//!
//! Each channel is modelled as `y'' = b0 u + xi` (eq. 23) with the total disturbance `xi` as a
//! third state, `x = [y, y', xi]`. In continuous time the observer gains are
//! `l = [3 w_o, 3 w_o^2, w_o^3]` (eq. 27-29), which place a triple pole at `-w_o`. Run by
//! forward Euler at `h = 1 ms` those gains put the discrete poles at `1 - w_o h`, which is
//! `-0.2` at the tuner's upper bandwidth of 1200 rad/s: the estimates ring with alternating
//! sign. This observer instead discretises the model with a zero-order hold and corrects it
//! with the current measurement (the "current observer" of Miklosovic, Radke and Gao, ACC 2006;
//! Herbst, arXiv 1908.04596):
//!
//! ```text
//! predict:  z- = Phi z + Gamma u[k-1]          Phi = exp(A h), Gamma = b0 [h^2/2, h, 0]
//! correct:  z  = z- + L (y[k] - z-_1)
//! ```
//!
//! The estimation error then evolves as `e[k] = (I - L C) Phi e[k-1]`, and the gains below put
//! all three of its eigenvalues at `beta = exp(-w_o h)`, the image of the continuous triple pole
//! under `z = exp(s h)`, for every `w_o > 0`.

/// A per-channel observer of `y'' = b0 u + xi`, `x = [y, y', xi]`, as the FSMADRC wiring
/// reads it: estimates `z = [z1, z2, z3]`, a bandwidth the tuner sets, a nominal input gain,
/// and bumpless starts.
///
/// [`Leso`] is the paper's. Another implementation may correct with other gains (weighing
/// noisy, held or late samples, for instance) behind the same interface.
pub trait Estimator {
    /// `[z1, z2, z3]`: position (m, rad), rate (m/s, rad/s), total disturbance (m/s^2,
    /// rad/s^2).
    fn state(&self) -> [f64; 3];

    /// Sample period `h`, s.
    fn sample_period(&self) -> f64;

    /// Nominal input gain `b0` (eq. 24).
    fn b0(&self) -> f64;

    /// Sets `b0` (positive and finite, which the caller guarantees) for the next prediction
    /// and law.
    fn set_b0(&mut self, b0: f64);

    /// Bandwidth `w_o`, rad/s.
    fn bandwidth(&self) -> f64;

    /// Changes the bandwidth from the next correction on.
    fn set_bandwidth(&mut self, w_o: f64);

    /// Sample periods predicted without a correction since the last one.
    fn uncorrected_periods(&self) -> u32;

    /// `Phi z + Gamma u`: the estimate predicted over `periods` sample periods with the input
    /// `u_applied` held over them, without changing the state.
    fn predicted(&self, u_applied: f64, periods: u32) -> [f64; 3];

    /// One sample: predicts over the `periods` sample periods since the last one (1 unless
    /// samples were missed) with the input actually applied (after saturation, so the
    /// estimate of `xi` is not corrupted by force the actuator never gave), then corrects with
    /// the measurement `y` taken now. Returns the new `[z1, z2, z3]`.
    fn update(&mut self, y: f64, u_applied: f64, periods: u32) -> [f64; 3];

    /// `periods` sample periods without a new measurement (a sensor that held its value): the
    /// prediction only. Returns the new `[z1, z2, z3]`.
    fn predict(&mut self, u_applied: f64, periods: u32) -> [f64; 3];

    /// Bumpless start from a measured position and the input applied last, as from a plant at
    /// rest held by `u_prev` ([`Leso::reset`]).
    fn reset(&mut self, y: f64, u_prev: f64);

    /// Re-seats the estimate on a measurement `y`, `y_dot` after an outage, keeping `z3`
    /// ([`Leso::resume`]).
    fn resume(&mut self, y: f64, y_dot: f64, u_applied: f64);

    /// Takes over from another control law mid-run: the disturbance estimate becomes `z3`,
    /// then the estimate is re-seated on `y`, `y_dot` as in [`Estimator::resume`].
    fn take_over(&mut self, y: f64, y_dot: f64, u_applied: f64, z3: f64);
}

/// One channel's observer: the estimates `z = [z1, z2, z3]` of `[y, y', xi]` and the gains for
/// its current bandwidth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leso {
    /// Sample period `h`, s.
    h: f64,
    /// `1 / h`, kept so that retuning needs no division.
    inv_h: f64,
    /// Nominal input gain `b0` (eq. 24).
    b0: f64,
    /// Observer bandwidth `w_o`, rad/s.
    w_o: f64,
    /// Current-observer gains for `w_o`.
    l: [f64; 3],
    /// `[z1, z2, z3]`: position (m, rad), rate (m/s, rad/s), total disturbance (m/s^2, rad/s^2).
    z: [f64; 3],
    /// Sample periods predicted without a correction since the last one (a sensor that held its
    /// value): the next correction spans them too.
    uncorrected: u32,
}

impl Leso {
    /// An observer at rest at zero. `w_o` (rad/s), `b0` and `h` (s) must be finite and positive.
    pub fn new(w_o: f64, b0: f64, h: f64) -> Self {
        Self {
            h,
            inv_h: 1.0 / h,
            b0,
            w_o,
            l: current_observer_gains(w_o, h),
            z: [0.0; 3],
            uncorrected: 0,
        }
    }

    /// Replaces the estimate with `z`, corrected by someone else's gains (an estimator built on
    /// this one's model, such as a Kalman correction); the next correction spans one period.
    pub fn set_corrected_state(&mut self, z: [f64; 3]) {
        self.z = z;
        self.uncorrected = 0;
    }

    /// The current-observer gains `[l1, l2, l3]` (dimensionless, 1/s, 1/s^2).
    pub fn gains(&self) -> [f64; 3] {
        self.l
    }

    /// The discrete pole `beta = exp(-w_o h)`, the triple eigenvalue of the error dynamics.
    pub fn pole(&self) -> f64 {
        (-self.w_o * self.h).exp()
    }

    /// The error transition matrix `(I - L C) Phi` (row-major), whose eigenvalues are the
    /// observer's poles; exposed so its spectrum can be checked.
    pub fn error_transition(&self) -> [[f64; 3]; 3] {
        let h = self.h;
        let phi = [[1.0, h, 0.5 * h * h], [0.0, 1.0, h], [0.0, 0.0, 1.0]];
        let mut m = phi;
        for (row, l) in m.iter_mut().zip(self.l) {
            for (entry, phi_first_row) in row.iter_mut().zip(phi[0]) {
                *entry -= l * phi_first_row;
            }
        }
        m
    }
}

impl Estimator for Leso {
    fn state(&self) -> [f64; 3] {
        self.z
    }

    fn sample_period(&self) -> f64 {
        self.h
    }

    fn b0(&self) -> f64 {
        self.b0
    }

    fn set_b0(&mut self, b0: f64) {
        self.b0 = b0;
    }

    fn bandwidth(&self) -> f64 {
        self.w_o
    }

    /// The gains are recomputed only when the bandwidth actually changes (one `expm1`, no
    /// allocation).
    fn set_bandwidth(&mut self, w_o: f64) {
        if w_o != self.w_o {
            self.w_o = w_o;
            self.l = gains_from_pole(w_o * self.h, self.inv_h);
        }
    }

    fn uncorrected_periods(&self) -> u32 {
        self.uncorrected
    }

    /// The double integrator driven by `z3 + b0 u`, held over `periods`.
    fn predicted(&self, u_applied: f64, periods: u32) -> [f64; 3] {
        let h = self.h * f64::from(periods.max(1));
        let [z1, z2, z3] = self.z;
        let acc = z3 + self.b0 * u_applied;
        [z1 + h * z2 + 0.5 * h * h * acc, z2 + h * acc, z3]
    }

    /// Predicting a single period across a gap would read the motion of the missed periods as
    /// an innovation, and the correction would turn it into a spike of `z3` of about
    /// `l3 y' h`: at `w_o = 1000 rad/s` and 0.5 m/s, 125 m/s^2 in one tick.
    ///
    /// After predictions without a correction ([`Estimator::predict`], a sensor that held its
    /// value) the correction spans the whole interval `T` since the last one: its gains are
    /// those of a sample period `T`, so that the error still contracts by the pole
    /// `exp(-w_o T)` per correction, the image of the same continuous pole. Gains for one
    /// period applied once per `T` would instead turn a position fix every 0.25 s into a kick
    /// of `z3` of `l3 e`, about `7e4 e` m/s^2 at `w_o = 533 rad/s`.
    fn update(&mut self, y: f64, u_applied: f64, periods: u32) -> [f64; 3] {
        let [p1, p2, p3] = self.predicted(u_applied, periods);
        let l = if self.uncorrected == 0 {
            self.l
        } else {
            let interval_s = self.h * f64::from(self.uncorrected.saturating_add(periods.max(1)));
            gains_from_pole(self.w_o * interval_s, 1.0 / interval_s)
        };
        let innovation = y - p1;
        self.z = [
            p1 + l[0] * innovation,
            p2 + l[1] * innovation,
            p3 + l[2] * innovation,
        ];
        self.uncorrected = 0;
        self.z
    }

    fn predict(&mut self, u_applied: f64, periods: u32) -> [f64; 3] {
        self.z = self.predicted(u_applied, periods);
        self.uncorrected = self.uncorrected.saturating_add(periods.max(1));
        self.z
    }

    /// `z = [y, 0, -b0 u]`.
    ///
    /// A plant at rest held by `u_prev` has `y'' = 0 = b0 u_prev + xi`, so `xi = -b0 u_prev`.
    /// With this state the next prediction, fed the same `u_prev`, is exactly stationary
    /// (`z3 + b0 u_prev = 0`), the innovation is zero, and a control law that cancels `z3`
    /// returns `u_prev`.
    ///
    /// This is the paper's initialisation, and right at a run's start. After an outage within
    /// a run the plant is not at rest and `z3` is still valid: [`Estimator::resume`].
    fn reset(&mut self, y: f64, u_prev: f64) {
        self.z = [y, 0.0, -self.b0 * u_prev];
        self.uncorrected = 0;
    }

    /// The state is set one period before the measurement, on the model's own trajectory
    /// driven by `z3 + b0 u_applied` (the inverse of the prediction in [`Estimator::update`]):
    /// `z2 = y' - h a`, `z1 = y - h y' + h^2 a / 2`. The update on this same measurement then
    /// predicts exactly onto `[y, y', z3]` and corrects nothing.
    fn resume(&mut self, y: f64, y_dot: f64, u_applied: f64) {
        let h = self.h;
        let z3 = self.z[2];
        let acc = z3 + self.b0 * u_applied;
        self.z = [y - h * y_dot + 0.5 * h * h * acc, y_dot - h * acc, z3];
        self.uncorrected = 0;
    }

    fn take_over(&mut self, y: f64, y_dot: f64, u_applied: f64, z3: f64) {
        self.z[2] = z3;
        self.resume(y, y_dot, u_applied);
    }
}

/// Gains of the ZOH current observer with a triple pole at `beta = exp(-w_o h)` for a
/// second-order plant (Miklosovic, Radke and Gao 2006; Herbst, arXiv 1908.04596):
/// `l1 = 1 - beta^3`, `l2 = 3 (1 - beta)^2 (1 + beta) / (2 h)`, `l3 = (1 - beta)^3 / h^2`.
/// `1 - beta` is formed with `expm1` so that small `w_o h` keeps its precision.
pub fn current_observer_gains(w_o: f64, h: f64) -> [f64; 3] {
    gains_from_pole(w_o * h, 1.0 / h)
}

/// The gains from `w_o h` and `1 / h`.
///
/// `1 - beta` comes from `expm1`, never from `1 - exp(-w_o h)`: besides the bits the
/// subtraction loses, `exp` can give results one unit in the last place apart in two binaries
/// on the same machine, where `expm1` agreed.
#[inline]
fn gains_from_pole(w_o_h: f64, inv_h: f64) -> [f64; 3] {
    let one_minus_beta = -(-w_o_h).exp_m1();
    let beta = 1.0 - one_minus_beta;
    let cube = one_minus_beta * one_minus_beta * one_minus_beta;
    [
        one_minus_beta * (1.0 + beta + beta * beta),
        1.5 * one_minus_beta * one_minus_beta * (1.0 + beta) * inv_h,
        cube * inv_h * inv_h,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    const H: f64 = 1e-3;

    #[test]
    fn predicting_through_held_samples_then_correcting_spans_the_interval() {
        // A plant gliding at 0.3 m/s with no force: after 249 predictions and one correction
        // with interval gains, the estimate's error shrinks as a regular correction at a
        // 0.25 s period would (pole exp(-w T) per correction), with no kick of z3.
        let (w, b0) = (4.0, 0.01);
        let mut leso = Leso::new(w, b0, H);
        leso.reset(0.1, 0.0);
        let y = |k: u64| 0.3 * k as f64 * H;
        for fix in 1..=40u64 {
            for k in (fix - 1) * 250 + 1..fix * 250 {
                leso.predict(0.0, 1);
                assert_eq!(leso.uncorrected_periods() as u64, k - (fix - 1) * 250);
            }
            leso.update(y(fix * 250), 0.0, 1);
            assert_eq!(leso.uncorrected_periods(), 0);
            assert!(
                leso.state()[2].abs() < 5.0,
                "z3 kicked to {}",
                leso.state()[2]
            );
        }
        let [z1, z2, _] = leso.state();
        assert!((z1 - y(10_000)).abs() < 1e-3, "z1 {z1}");
        assert!((z2 - 0.3).abs() < 1e-3, "z2 {z2}");
    }

    #[test]
    fn a_corrected_state_from_elsewhere_ends_the_held_interval() {
        let mut leso = Leso::new(400.0, 1.0, H);
        leso.predict(0.0, 3);
        assert_eq!(leso.uncorrected_periods(), 3);
        leso.set_corrected_state([1.0, 2.0, 3.0]);
        assert_eq!(leso.state(), [1.0, 2.0, 3.0]);
        assert_eq!(leso.uncorrected_periods(), 0);
    }
}
