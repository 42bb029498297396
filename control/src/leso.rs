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

use crate::kalman::{ChannelNoise, Covariance, SampleSteps};

/// One channel's observer: the estimates `z = [z1, z2, z3]` of `[y, y', xi]` and the gains for
/// its current bandwidth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leso {
    /// Sample period `h`, s.
    h: f64,
    /// `1 / h`, kept so that retuning needs no division.
    inv_h: f64,
    /// Nominal input gain `b0` (eq. 24; `(M^-1)_ii` of the plant, see `config::DEFAULT_B0`).
    b0: f64,
    /// Observer bandwidth `w_o`, rad/s.
    w_o: f64,
    /// Current-observer gains for `w_o`.
    l: [f64; 3],
    /// `[z1, z2, z3]`: position (m, rad), rate (m/s, rad/s), total disturbance (m/s^2, rad/s^2).
    z: [f64; 3],
    /// Largest bandwidth [`Leso::set_bandwidth`] grants, rad/s (infinite unless the sensors
    /// bound it, [`crate::sensing`]).
    w_max: f64,
    /// Sample periods predicted without a correction since the last one (a sensor that held its
    /// value): the next correction spans them too.
    uncorrected: u32,
    /// Largest `w_o T` of one correction spanning `T` (infinite unless the sensors bound it):
    /// after a dropout the correction is then no closer to deadbeat than a regular one.
    max_pole_per_correction: f64,
    /// Start by averaging the fixes (under a sensor suite): the `n`-th correction after a reset
    /// has at least the position gain `l1 = 1 / n`, what a Kalman filter with no prior
    /// gives, until the bandwidth's own gain is larger. Otherwise a position bound of tens of
    /// seconds would keep the first fix's noise in `z1` for as long.
    averaging_start: bool,
    /// Corrections since the last reset.
    corrections: u32,
    /// Under a sensor suite (when the policy asks for it): the estimate's covariance, whose
    /// Kalman gains replace the bandwidth's ([`crate::kalman`]).
    kalman: Option<Covariance>,
    /// The acceleration `z3 + b0 u` of the last prediction (m/s^2, rad/s^2), with which the
    /// Kalman correction runs the estimate back over a sample's latency.
    acceleration: f64,
}

impl Leso {
    /// An observer at rest at zero. `w_o` (rad/s), `b0` and `h` (s) must be finite and positive
    /// (the controller config checks them).
    pub fn new(w_o: f64, b0: f64, h: f64) -> Self {
        Self {
            h,
            inv_h: 1.0 / h,
            b0,
            w_o,
            l: current_observer_gains(w_o, h),
            z: [0.0; 3],
            w_max: f64::INFINITY,
            uncorrected: 0,
            max_pole_per_correction: f64::INFINITY,
            averaging_start: false,
            corrections: 0,
            kalman: None,
            acceleration: 0.0,
        }
    }

    /// Corrects with the Kalman gains of `noise` from now on (`None`: the bandwidth's gains).
    /// The bandwidth [`Leso::set_bandwidth`] sets stays a ceiling: a sample's variance is
    /// taken as at least what makes the filter's bandwidth `w_o` (module docs of
    /// [`crate::kalman`]), so a noiseless sensor gives the LESO's speed, not a deadbeat filter.
    pub fn set_kalman(&mut self, noise: Option<ChannelNoise>) {
        self.kalman = noise.map(|n| Covariance::new(n, self.h));
    }

    /// The estimate's covariance under the Kalman correction.
    pub fn covariance(&self) -> Option<&Covariance> {
        self.kalman.as_ref()
    }

    /// The variances the Kalman correction weighs a position and a rate sample by, for a
    /// correction spanning `interval_s`: the sensor's, but never below what would make the
    /// filter faster than `w_o` (`(q / (r T))^(1/6) <= w_o` for the position,
    /// `(q / (r T))^(1/4) <= w_o` for the rate). Zeros without the Kalman correction.
    fn kalman_sample_vars(&self, interval_s: f64) -> (f64, Option<f64>) {
        let Some(covariance) = &self.kalman else {
            return (0.0, None);
        };
        let noise = covariance.noise();
        let w2 = self.w_o * self.w_o;
        let position = noise
            .position_var
            .max(noise.disturbance_psd / (w2 * w2 * w2 * interval_s));
        let rate = noise
            .rate_var
            .map(|var| var.max(noise.disturbance_psd / (w2 * w2 * interval_s)));
        (position, rate)
    }

    /// What a fresh sample does to the estimate once the Kalman correction has settled, for
    /// samples every `interval_periods` periods at the present bandwidth ceiling; `None`
    /// without the Kalman correction. Set-up only (it iterates the filter to steady state).
    pub fn settled_sample_steps(&self, interval_periods: u32) -> Option<SampleSteps> {
        let mut covariance = self.kalman?;
        let interval_s = self.h * f64::from(interval_periods.max(1));
        let (position_var, rate_var) = self.kalman_sample_vars(interval_s);
        let mut steps = SampleSteps {
            position: ([0.0; 3], 0.0),
            rate: None,
        };
        // The slowest filter of interest settles within a few of its time constants; 2,000
        // samples cover w T down to about 1e-3.
        for _ in 0..2000 {
            covariance.predict(interval_periods);
            steps.position = covariance.correct_with_innovation_var(0, position_var);
            steps.rate = rate_var.map(|var| covariance.correct_with_innovation_var(1, var));
        }
        Some(steps)
    }

    /// Turns the averaging start on (see the field's documentation).
    pub fn set_averaging_start(&mut self, on: bool) {
        self.averaging_start = on;
    }

    /// Bounds `w_o T` of every correction spanning more than one period (see
    /// [`Leso::update`]).
    pub fn set_max_pole_per_correction(&mut self, max_w_t: f64) {
        self.max_pole_per_correction = max_w_t;
    }

    /// Bounds the bandwidth to `w_max` (rad/s) from now on, lowering it at once if above.
    pub fn set_bandwidth_limit(&mut self, w_max: f64) {
        self.w_max = w_max;
        self.set_bandwidth(self.w_o);
    }

    /// Bumpless start from a measured position and the input applied last: `z = [y, 0, -b0 u]`.
    ///
    /// A plant at rest held by `u_prev` has `y'' = 0 = b0 u_prev + xi`, so `xi = -b0 u_prev`.
    /// With this state the next prediction, fed the same `u_prev`, is exactly stationary
    /// (`z3 + b0 u_prev = 0`), the innovation is zero, and a control law that cancels `z3`
    /// returns `u_prev`.
    ///
    /// This is the design's initialisation, and right at a run's start. After an outage within
    /// a run the plant is not at rest and `z3` is still valid: [`Leso::resume`] (a departure
    /// from the design, which names only this one).
    pub fn reset(&mut self, y: f64, u_prev: f64) {
        self.z = [y, 0.0, -self.b0 * u_prev];
        self.uncorrected = 0;
        if let Some(covariance) = &mut self.kalman {
            covariance.reset();
        }
        // The reset's own measurement is the first fix.
        self.corrections = 1;
    }

    /// Re-seats the estimate on a measurement `y`, `y_dot` after an outage, keeping `z3`.
    ///
    /// The state is set one period before the measurement, on the model's own trajectory
    /// driven by `z3 + b0 u_applied` (the inverse of the prediction in [`Leso::update`]):
    /// `z2 = y' - h a`, `z1 = y - h y' + h^2 a / 2`. The update on this same measurement then
    /// predicts exactly onto `[y, y', z3]` and corrects nothing.
    pub fn resume(&mut self, y: f64, y_dot: f64, u_applied: f64) {
        let h = self.h;
        let z3 = self.z[2];
        let acc = z3 + self.b0 * u_applied;
        self.z = [y - h * y_dot + 0.5 * h * h * acc, y_dot - h * acc, z3];
        self.uncorrected = 0;
        if let Some(covariance) = &mut self.kalman {
            covariance.reseat();
        }
    }

    /// Takes over from another control law mid-run: the disturbance estimate becomes `z3`
    /// (chosen by the caller so that its law continues the applied force), then the estimate
    /// is re-seated on `y`, `y_dot` as in [`Leso::resume`].
    pub fn take_over(&mut self, y: f64, y_dot: f64, u_applied: f64, z3: f64) {
        self.z[2] = z3;
        self.resume(y, y_dot, u_applied);
    }

    /// Changes the bandwidth (at most the limit, [`Leso::set_bandwidth_limit`]); the gains are
    /// recomputed only when it actually changes (one `exp`, no allocation).
    pub fn set_bandwidth(&mut self, w_o: f64) {
        let w_o = w_o.min(self.w_max);
        if w_o != self.w_o {
            self.w_o = w_o;
            self.l = gains_from_pole(w_o * self.h, self.inv_h);
        }
    }

    /// One sample: predicts over the `periods` sample periods since the last one (1 unless
    /// samples were missed) with the input actually applied, held over them (after
    /// saturation, so the estimate of `xi` is not corrupted by force the actuator never gave),
    /// then corrects with the measurement `y` taken now. Returns the new `[z1, z2, z3]`.
    ///
    /// Predicting a single period across a gap would read the motion of the missed periods as
    /// an innovation, and the correction would turn it into a spike of `z3` of about
    /// `l3 y' h`: at `w_o = 1000 rad/s` and 0.5 m/s, 125 m/s^2 in one tick.
    ///
    /// After predictions without a correction ([`Leso::predict`], a sensor that held its value)
    /// the correction spans the whole interval `T` since the last one: its gains are those of a
    /// sample period `T`, so that the error still contracts by the pole `exp(-w_o T)` per
    /// correction, the image of the same continuous pole. Gains for one period applied once per
    /// `T` would instead turn a position fix every 0.25 s into a kick of `z3` of `l3 e`, about
    /// `7e4 e` m/s^2 at `w_o = 533 rad/s`.
    ///
    /// Under the Kalman correction ([`Leso::set_kalman`]) the gains are the covariance's
    /// instead (the interval, the bandwidth limit and the averaging start do not apply), and the
    /// sample is compared with the estimate of the time it was taken.
    pub fn update(&mut self, y: f64, u_applied: f64, periods: u32) -> [f64; 3] {
        let [p1, p2, p3] = self.predicted(u_applied, periods);
        let interval_s = self.h * f64::from(self.uncorrected.saturating_add(periods.max(1)));
        let (position_var, _) = self.kalman_sample_vars(interval_s);
        if let Some(covariance) = &mut self.kalman {
            covariance.predict(periods);
            let noise = *covariance.noise();
            let l = covariance.correct(0, position_var);
            // The sample is `latency_s` old: compare it with the estimate then, the
            // prediction run back over the latency with this period's acceleration (exact
            // while the input held over it).
            let tau = noise.latency_s;
            let acc = p3 + self.b0 * u_applied;
            self.acceleration = acc;
            let innovation = y - (p1 - tau * p2 + 0.5 * tau * tau * acc);
            self.z = [
                p1 + l[0] * innovation,
                p2 + l[1] * innovation,
                p3 + l[2] * innovation,
            ];
            self.uncorrected = 0;
            return self.z;
        }
        let mut w_t = (self.w_o * interval_s).min(self.max_pole_per_correction);
        let mut floored = false;
        if self.averaging_start {
            self.corrections = self.corrections.saturating_add(1);
            // l1 = 1 - beta^3 >= 1 / n  <=>  w T >= ln(n / (n - 1)) / 3.
            let n = f64::from(self.corrections);
            let floor = (1.0 / (n - 1.0)).ln_1p() / 3.0;
            if floor > w_t {
                w_t = floor;
                floored = true;
            }
        }
        let l = if self.uncorrected == 0 && !floored {
            self.l
        } else {
            gains_from_pole(w_t, 1.0 / interval_s)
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

    /// One sample period (or `periods`) without a measurement: the model's prediction only,
    /// with the input applied. Returns the new `[z1, z2, z3]`.
    pub fn predict(&mut self, u_applied: f64, periods: u32) -> [f64; 3] {
        self.z = self.predicted(u_applied, periods);
        self.uncorrected = self.uncorrected.saturating_add(periods.max(1));
        if let Some(covariance) = &mut self.kalman {
            covariance.predict(periods);
        }
        self.z
    }

    /// A second correction, from a measured rate `y_dot` taken with the position just
    /// corrected on: `[z2, z3]` move towards it with the gains of a two-state current observer
    /// (`y'' = z3 + b0 u`, output `y'`) whose double pole is `exp(-w_rate T)`,
    /// `[1 - beta^2, (1 - beta)^2 / T]`, `T` the interval the last correction spanned and
    /// `w_rate` (rad/s) the rate loop's own bandwidth.
    ///
    /// Under the Kalman correction the rate sample's own Kalman gains instead (`w_rate` unused),
    /// its variance at least what keeps the rate loop within `w_o`: `(q / (r T))^(1/4) <= w_o`.
    pub fn correct_rate(&mut self, y_dot: f64, w_rate: f64, interval_periods: u32) {
        let interval_s = self.h * f64::from(interval_periods.max(1));
        let (_, rate_var) = self.kalman_sample_vars(interval_s);
        if let Some(covariance) = &mut self.kalman {
            let noise = *covariance.noise();
            let Some(rate_var) = rate_var else {
                return;
            };
            let l = covariance.correct(1, rate_var);
            let innovation = y_dot - (self.z[1] - noise.latency_s * self.acceleration);
            for (z, l) in self.z.iter_mut().zip(l) {
                *z += l * innovation;
            }
            return;
        }
        let w_t = (w_rate * interval_s).min(self.max_pole_per_correction);
        let one_minus_beta = -(-w_t).exp_m1();
        let beta = 1.0 - one_minus_beta;
        let innovation = y_dot - self.z[1];
        self.z[1] += (1.0 - beta * beta) * innovation;
        self.z[2] += one_minus_beta * one_minus_beta / interval_s * innovation;
    }

    /// Sample periods predicted since the last correction.
    pub fn uncorrected_periods(&self) -> u32 {
        self.uncorrected
    }

    /// `Phi z + Gamma u`: the double integrator driven by `z3 + b0 u`, held over `periods`.
    pub fn predicted(&self, u_applied: f64, periods: u32) -> [f64; 3] {
        let h = self.h * f64::from(periods.max(1));
        let [z1, z2, z3] = self.z;
        let acc = z3 + self.b0 * u_applied;
        [z1 + h * z2 + 0.5 * h * h * acc, z2 + h * acc, z3]
    }

    /// `[z1, z2, z3]`.
    pub fn state(&self) -> [f64; 3] {
        self.z
    }

    /// Sample period `h`, s.
    pub fn sample_period(&self) -> f64 {
        self.h
    }

    /// Bandwidth `w_o`, rad/s.
    pub fn bandwidth(&self) -> f64 {
        self.w_o
    }

    /// Sets the nominal input gain `b0` (positive and finite, which the caller guarantees) for
    /// the next prediction and law. Under `b0_mode = "model"` it follows the configuration and
    /// the payload every tick (`crate::input_gain`).
    pub fn set_b0(&mut self, b0: f64) {
        self.b0 = b0;
    }

    /// Nominal input gain `b0`.
    pub fn b0(&self) -> f64 {
        self.b0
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

/// Gains of the ZOH current observer with a triple pole at `beta = exp(-w_o h)` for a
/// second-order plant (Miklosovic, Radke and Gao 2006; Herbst, arXiv 1908.04596):
/// `l1 = 1 - beta^3`, `l2 = 3 (1 - beta)^2 (1 + beta) / (2 h)`, `l3 = (1 - beta)^3 / h^2`.
/// `1 - beta` is formed with `expm1` so that small `w_o h` keeps its precision.
pub fn current_observer_gains(w_o: f64, h: f64) -> [f64; 3] {
    gains_from_pole(w_o * h, 1.0 / h)
}

/// `1 - beta` comes from `expm1`, never from `1 - exp(-w_o h)`: besides the bits the
/// subtraction loses, `exp` gave results one unit in the last place apart in the daemon and in
/// the in-process runner on the same machine (the two are separate binaries), which broke
/// lockstep's bit-identity with in-process runs; `expm1` agrees across both.
/// The gains from `w_o h` and `1 / h`.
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

    /// A glide at constant speed, fixes every 250 periods taken `latency` periods before they
    /// arrive, rates measured with them: the Kalman observer's estimate at the end.
    fn kalman_glide(latency: u32, compensate: bool) -> [f64; 3] {
        let noise = ChannelNoise {
            position_var: 0.05 * 0.05,
            rate_var: Some(0.005 * 0.005),
            disturbance_psd: 0.04,
            disturbance_scale: 3.0,
            latency_s: if compensate {
                f64::from(latency) * H
            } else {
                0.0
            },
        };
        let mut leso = Leso::new(500.0, 0.01, H);
        leso.set_kalman(Some(noise));
        let speed = 0.5;
        leso.reset(0.0, 0.0);
        leso.resume(0.0, speed, 0.0);
        let y = |k: u32| speed * f64::from(k) * H;
        for k in 1..=10_000u32 {
            if k % 250 == latency {
                leso.update(y(k - latency), 0.0, 1);
                leso.correct_rate(speed, 0.0, 1);
            } else {
                leso.predict(0.0, 1);
            }
        }
        let [z1, z2, z3] = leso.state();
        [z1 - y(10_000), z2 - speed, z3]
    }

    #[test]
    fn the_kalman_observer_compares_a_late_sample_with_the_estimate_of_its_time() {
        // Noiseless samples 5 periods old at 0.5 m/s: read as new they put the position
        // estimate about 2.5 mm behind; compared with the estimate of their time, not.
        let late = kalman_glide(5, false);
        let compensated = kalman_glide(5, true);
        assert!(late[0] < -1e-3, "uncompensated error {late:?}");
        assert!(
            compensated[0].abs() < 1e-4,
            "compensated error {compensated:?} (uncompensated {late:?})"
        );
        assert!(compensated[1].abs() < 1e-4 && compensated[2].abs() < 1e-3);
    }

    #[test]
    fn the_bandwidth_limit_caps_what_the_tuner_asks_for() {
        let mut leso = Leso::new(800.0, 1.0, H);
        leso.set_bandwidth_limit(50.0);
        assert_eq!(leso.bandwidth(), 50.0);
        leso.set_bandwidth(1200.0);
        assert_eq!(leso.bandwidth(), 50.0);
        leso.set_bandwidth(20.0);
        assert_eq!(leso.bandwidth(), 20.0);
    }
}
