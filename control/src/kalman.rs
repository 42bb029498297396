//! The Kalman-corrected observer of one channel under a sensor suite.
//!
//! The observer's model is the LESO's (eq. 23, 26): `x = [y, y', xi]`, `y'' = b0 u + xi`, held
//! input. Under perfect sensing its gains come from the bandwidth `w_o` (eq. 27-29) and every
//! sample is as good as the next. A real sensor is not: fixes arrive every 0.25 s with
//! centimetres of noise, a rate sensor may be far better than the position it drifts from, and
//! an outage leaves the estimate uncertain for a while. Gains from a bandwidth cannot weigh
//! these; the Kalman gains of the same model can. [`Covariance`] tracks the estimate's
//! covariance `P` and gives those gains, [`KalmanObserver`] corrects the LESO's estimate with
//! them:
//!
//! ```text
//! every period:   P = Phi P Phi^T + Q(h)           (held samples too)
//! a fresh fix:    K = P c^T / (c P c^T + r),  z += K (y - c z),  P = (I - K c) P
//! ```
//!
//! with `c = [1, 0, 0]` for a position fix (variance `r` = noise plus quantization) and
//! `c = [0, 1, 0]` for a rate sample. The disturbance is modelled as a random walk of
//! intensity `q` (`(m/s^2)^2 / s`, white noise on `xi'`):
//!
//! ```text
//! Q(T) = q [[T^5/20, T^4/8, T^3/6], [T^4/8, T^3/3, T^2/2], [T^3/6, T^2/2, T]]
//! ```
//!
//! the exact discretisation over any interval `T`, so a gap of many periods costs one
//! evaluation. `q` is set from the actuators' reach: a disturbance that can wander over the
//! whole acceleration the actuator gives (`limit b0`) within [`crate::sensing::SensingPolicy`]'s
//! `disturbance_time_s`. For a triple integrator measured with noise intensity `r T` the
//! steady-state filter's bandwidth is `(q / (r T))^(1/6)`: noisier or slower sensors get slower
//! gains without a separate bound.

use fsmadrc::{Estimator, Leso};

/// One channel's noise model: what the filter weighs the samples and the model by.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChannelNoise {
    /// Variance of a position sample (noise plus `quantization^2 / 12`), m^2 or rad^2.
    pub position_var: f64,
    /// Variance of a rate sample, (m/s)^2 or (rad/s)^2; `None` when rates are not measured.
    pub rate_var: Option<f64>,
    /// Intensity `q` of the disturbance's random walk, (m/s^2)^2/s or (rad/s^2)^2/s.
    pub disturbance_psd: f64,
    /// Reach of the disturbance, `limit b0` (m/s^2, rad/s^2), which sets the prior at a reset.
    pub disturbance_scale: f64,
    /// How old a sample is when it arrives, s: the innovation compares it with the estimate
    /// as it was then ([`KalmanObserver`]).
    pub latency_s: f64,
}

type Matrix3 = [[f64; 3]; 3];

/// The disturbance's prior standard deviation at a start from rest, as a fraction of its reach.
const START_DISTURBANCE_FRACTION: f64 = 0.1;

/// The covariance of one channel's estimate and the gains it gives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Covariance {
    p: Matrix3,
    noise: ChannelNoise,
    /// Sample period `h`, s.
    h: f64,
    /// `Q(h)`, the usual one-period step.
    q_one_period: Matrix3,
}

impl Covariance {
    /// `noise` for an observer of sample period `h` (s), starting as after [`Covariance::reset`].
    pub fn new(noise: ChannelNoise, h: f64) -> Self {
        let mut covariance = Self {
            p: [[0.0; 3]; 3],
            noise,
            h,
            q_one_period: process_noise(noise.disturbance_psd, h),
        };
        covariance.reset();
        covariance
    }

    pub fn noise(&self) -> &ChannelNoise {
        &self.noise
    }

    /// The prior of a start from rest on one fix (see [`Estimator::reset`]): the fix's
    /// variance on `y`; on `y'` the rate sensor's, or without one the rate a tenth of the
    /// disturbance's reach gives in 0.1 s; on `xi` a tenth of its reach (the start assumes the
    /// plant at rest under the last input, `xi = -b0 u`). A prior of the whole reach would let
    /// the first rate samples, one period apart, set `xi` from their noise: 5 mm/s over 1 ms
    /// reads as 5 m/s^2.
    pub fn reset(&mut self) {
        let n = &self.noise;
        let xi_std = START_DISTURBANCE_FRACTION * n.disturbance_scale;
        let rate_var = n.rate_var.unwrap_or((0.1 * xi_std).powi(2));
        self.p = [
            [n.position_var, 0.0, 0.0],
            [0.0, rate_var, 0.0],
            [0.0, 0.0, xi_std * xi_std],
        ];
    }

    /// Re-seated on a measurement (an outage's end, a take-over): `y` (and `y'` where measured)
    /// are as good as one sample, the disturbance keeps what it had.
    pub fn reseat(&mut self) {
        let n = self.noise;
        let rate_var = n.rate_var.unwrap_or(self.p[1][1]);
        let xi_var = self.p[2][2];
        self.p = [
            [n.position_var, 0.0, 0.0],
            [0.0, rate_var, 0.0],
            [0.0, 0.0, xi_var],
        ];
    }

    /// `P = Phi P Phi^T + Q` over `periods` sample periods.
    pub fn predict(&mut self, periods: u32) {
        let periods = periods.max(1);
        let t = self.h * f64::from(periods);
        let q = if periods == 1 {
            self.q_one_period
        } else {
            process_noise(self.noise.disturbance_psd, t)
        };
        let phi = [[1.0, t, 0.5 * t * t], [0.0, 1.0, t], [0.0, 0.0, 1.0]];
        let mut phi_p = [[0.0; 3]; 3];
        for (row, phi_row) in phi_p.iter_mut().zip(&phi) {
            for (j, entry) in row.iter_mut().enumerate() {
                *entry = (0..3).map(|k| phi_row[k] * self.p[k][j]).sum();
            }
        }
        for i in 0..3 {
            for j in 0..3 {
                self.p[i][j] = (0..3).map(|k| phi_p[i][k] * phi[j][k]).sum::<f64>() + q[i][j];
            }
        }
    }

    /// The gain of a sample of state `row` (0: position, 1: rate) with variance `var`, and the
    /// covariance after it: `K = P c^T / (c P c^T + var)`, `P = (I - K c) P`, symmetrised.
    pub fn correct(&mut self, row: usize, var: f64) -> [f64; 3] {
        self.correct_with_innovation_var(row, var).0
    }

    /// [`Covariance::correct`], also returning the innovation's variance `c P c^T + var`.
    pub fn correct_with_innovation_var(&mut self, row: usize, var: f64) -> ([f64; 3], f64) {
        let s = self.p[row][row] + var;
        if s <= 0.0 || !s.is_finite() {
            return ([0.0; 3], 0.0);
        }
        let k = [self.p[0][row] / s, self.p[1][row] / s, self.p[2][row] / s];
        let c_p = self.p[row];
        for (i, row_p) in self.p.iter_mut().enumerate() {
            for (j, entry) in row_p.iter_mut().enumerate() {
                *entry -= k[i] * c_p[j];
            }
        }
        for i in 0..3 {
            for j in 0..i {
                let mean = 0.5 * (self.p[i][j] + self.p[j][i]);
                self.p[i][j] = mean;
                self.p[j][i] = mean;
            }
        }
        (k, s)
    }

    /// The covariance, row-major.
    pub fn matrix(&self) -> Matrix3 {
        self.p
    }
}

/// What one fresh sample does to the estimate once the filter has settled: the gain and the
/// innovation variance of its position correction and, where rates are measured, of its rate
/// correction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleSteps {
    pub position: ([f64; 3], f64),
    pub rate: Option<([f64; 3], f64)>,
}

impl SampleSteps {
    /// The standard deviation of the step a fresh sample causes in `g . z`, for a law that
    /// weighs the estimate `z = [z1, z2, z3]` by `g`: `sqrt(sum_j (g . K_j)^2 S_j)`.
    pub fn std_of(&self, g: &[f64; 3]) -> f64 {
        let step = |k: &[f64; 3], s: f64| (g[0] * k[0] + g[1] * k[1] + g[2] * k[2]).powi(2) * s;
        let mut var = step(&self.position.0, self.position.1);
        if let Some((k, s)) = &self.rate {
            var += step(k, *s);
        }
        var.sqrt()
    }
}

/// The LESO's model and estimate, corrected with the Kalman gains of the channel's sensor
/// ([`Covariance`]) instead of the bandwidth's.
///
/// The bandwidth the law sets (the tuner's, or the config's) stays a ceiling: a sample's
/// variance is taken as at least what makes the filter's bandwidth `w_o` (module docs), so a
/// noiseless sensor gives the LESO's speed, not a deadbeat filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KalmanObserver {
    /// The model (`b0`, `h`), the estimate, the bandwidth ceiling and the held periods.
    leso: Leso,
    covariance: Covariance,
    /// The acceleration `z3 + b0 u` of the last prediction (m/s^2, rad/s^2), with which the
    /// correction runs the estimate back over a sample's latency.
    acceleration: f64,
}

impl KalmanObserver {
    /// `leso`'s model, estimate and bandwidth, corrected by the gains of `noise`.
    pub fn new(leso: Leso, noise: ChannelNoise) -> Self {
        Self {
            covariance: Covariance::new(noise, leso.sample_period()),
            leso,
            acceleration: 0.0,
        }
    }

    /// The estimate's covariance.
    pub fn covariance(&self) -> &Covariance {
        &self.covariance
    }

    /// The variances the correction weighs a position and a rate sample by, for a correction
    /// spanning `interval_s`: the sensor's, but never below what would make the filter faster
    /// than `w_o` (`(q / (r T))^(1/6) <= w_o` for the position, `(q / (r T))^(1/4) <= w_o` for
    /// the rate).
    fn sample_vars(&self, interval_s: f64) -> (f64, Option<f64>) {
        let noise = self.covariance.noise();
        let w_o = self.leso.bandwidth();
        let w2 = w_o * w_o;
        let position = noise
            .position_var
            .max(noise.disturbance_psd / (w2 * w2 * w2 * interval_s));
        let rate = noise
            .rate_var
            .map(|var| var.max(noise.disturbance_psd / (w2 * w2 * interval_s)));
        (position, rate)
    }

    /// What a fresh sample does to the estimate once the correction has settled, for samples
    /// every `interval_periods` periods at the present bandwidth ceiling. Set-up only (it
    /// iterates the filter to steady state).
    pub fn settled_sample_steps(&self, interval_periods: u32) -> SampleSteps {
        let mut covariance = self.covariance;
        let interval_s = self.leso.sample_period() * f64::from(interval_periods.max(1));
        let (position_var, rate_var) = self.sample_vars(interval_s);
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
        steps
    }

    /// A second correction, from a measured rate `y_dot` taken with the position just
    /// corrected on, `interval_periods` the interval that correction spanned: the rate
    /// sample's own Kalman gains, its variance at least what keeps the rate loop within `w_o`.
    /// Nothing without a rate sensor.
    pub fn correct_rate(&mut self, y_dot: f64, interval_periods: u32) {
        let interval_s = self.leso.sample_period() * f64::from(interval_periods.max(1));
        let (_, rate_var) = self.sample_vars(interval_s);
        let latency_s = self.covariance.noise().latency_s;
        let Some(rate_var) = rate_var else {
            return;
        };
        let l = self.covariance.correct(1, rate_var);
        let mut z = self.leso.state();
        let innovation = y_dot - (z[1] - latency_s * self.acceleration);
        for (z, l) in z.iter_mut().zip(l) {
            *z += l * innovation;
        }
        self.leso.set_corrected_state(z);
    }
}

impl Estimator for KalmanObserver {
    fn state(&self) -> [f64; 3] {
        self.leso.state()
    }

    fn sample_period(&self) -> f64 {
        self.leso.sample_period()
    }

    fn b0(&self) -> f64 {
        self.leso.b0()
    }

    fn set_b0(&mut self, b0: f64) {
        self.leso.set_b0(b0);
    }

    fn bandwidth(&self) -> f64 {
        self.leso.bandwidth()
    }

    /// The ceiling of the filter's bandwidth.
    fn set_bandwidth(&mut self, w_o: f64) {
        self.leso.set_bandwidth(w_o);
    }

    fn uncorrected_periods(&self) -> u32 {
        self.leso.uncorrected_periods()
    }

    fn predicted(&self, u_applied: f64, periods: u32) -> [f64; 3] {
        self.leso.predicted(u_applied, periods)
    }

    /// The gains are the covariance's, and the sample is compared with the estimate of the
    /// time it was taken.
    fn update(&mut self, y: f64, u_applied: f64, periods: u32) -> [f64; 3] {
        let [p1, p2, p3] = self.leso.predicted(u_applied, periods);
        let held = self.leso.uncorrected_periods();
        let interval_s = self.leso.sample_period() * f64::from(held.saturating_add(periods.max(1)));
        let (position_var, _) = self.sample_vars(interval_s);
        self.covariance.predict(periods);
        let tau = self.covariance.noise().latency_s;
        let l = self.covariance.correct(0, position_var);
        // The sample is `latency_s` old: compare it with the estimate then, the prediction
        // run back over the latency with this period's acceleration (exact while the input
        // held over it).
        let acc = p3 + self.leso.b0() * u_applied;
        self.acceleration = acc;
        let innovation = y - (p1 - tau * p2 + 0.5 * tau * tau * acc);
        self.leso.set_corrected_state([
            p1 + l[0] * innovation,
            p2 + l[1] * innovation,
            p3 + l[2] * innovation,
        ]);
        self.leso.state()
    }

    fn predict(&mut self, u_applied: f64, periods: u32) -> [f64; 3] {
        self.covariance.predict(periods);
        self.leso.predict(u_applied, periods)
    }

    fn reset(&mut self, y: f64, u_prev: f64) {
        self.leso.reset(y, u_prev);
        self.covariance.reset();
    }

    fn resume(&mut self, y: f64, y_dot: f64, u_applied: f64) {
        self.leso.resume(y, y_dot, u_applied);
        self.covariance.reseat();
    }

    fn take_over(&mut self, y: f64, y_dot: f64, u_applied: f64, z3: f64) {
        self.leso.take_over(y, y_dot, u_applied, z3);
        self.covariance.reseat();
    }
}

/// `Q(T)` of a random walk of intensity `q` on the disturbance (module docs).
fn process_noise(q: f64, t: f64) -> Matrix3 {
    let t2 = t * t;
    let t3 = t2 * t;
    [
        [q * t3 * t2 / 20.0, q * t2 * t2 / 8.0, q * t3 / 6.0],
        [q * t2 * t2 / 8.0, q * t3 / 3.0, q * t2 / 2.0],
        [q * t3 / 6.0, q * t2 / 2.0, q * t],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noise(position_var: f64, rate_var: Option<f64>) -> ChannelNoise {
        ChannelNoise {
            position_var,
            rate_var,
            disturbance_psd: 10.0,
            disturbance_scale: 3.0,
            latency_s: 0.0,
        }
    }

    #[test]
    fn the_steady_state_bandwidth_is_the_sixth_root_of_q_over_r_t() {
        // Position fixes only, every period: after many fixes the filter's error dynamics
        // settle, and its position gain is that of a triple pole near (q / (r h))^(1/6).
        let h = 1e-3;
        let r = 1e-8;
        let mut p = Covariance::new(noise(r, None), h);
        let mut k = [0.0; 3];
        for _ in 0..20_000 {
            p.predict(1);
            k = p.correct(0, r);
        }
        let w = (10.0 / (r * h)).powf(1.0 / 6.0);
        // A triple pole exp(-w h) gives l1 = 1 - exp(-3 w h); the Kalman filter's poles are a
        // Butterworth pattern of radius w, whose l1 is 2 w h to first order.
        let l1_butterworth = 2.0 * w * h;
        assert!(
            (k[0] / l1_butterworth - 1.0).abs() < 0.15,
            "l1 {} against {l1_butterworth}",
            k[0]
        );
    }

    #[test]
    fn a_clean_rate_sensor_carries_the_rate_and_a_noisy_fix_moves_little() {
        // 4 Hz fixes of 5 cm and a rate sensor of 5 mm/s: the rate sample's gain on z2 is
        // near one, the fix's on z1 small.
        let h = 1e-3;
        let mut p = Covariance::new(noise(0.05 * 0.05, Some(0.005 * 0.005)), h);
        let (mut k_pos, mut k_rate) = ([0.0; 3], [0.0; 3]);
        for _ in 0..200 {
            p.predict(250);
            k_pos = p.correct(0, 0.05 * 0.05);
            k_rate = p.correct(1, 0.005 * 0.005);
        }
        assert!(k_rate[1] > 0.8, "rate gain {k_rate:?}");
        assert!(k_pos[0] < 0.5, "fix gain {k_pos:?}");
        let m = p.matrix();
        assert!(m[0][0] > 0.0 && m[1][1] > 0.0 && m[2][2] > 0.0);
    }

    /// A glide at constant speed, fixes every 250 periods taken `latency` periods before they
    /// arrive, rates measured with them: the observer's estimate error at the end.
    fn glide(latency: u32, compensate: bool) -> [f64; 3] {
        const H: f64 = 1e-3;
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
        let mut observer = KalmanObserver::new(Leso::new(500.0, 0.01, H), noise);
        let speed = 0.5;
        observer.reset(0.0, 0.0);
        observer.resume(0.0, speed, 0.0);
        let y = |k: u32| speed * f64::from(k) * H;
        for k in 1..=10_000u32 {
            if k % 250 == latency {
                observer.update(y(k - latency), 0.0, 1);
                observer.correct_rate(speed, 1);
            } else {
                observer.predict(0.0, 1);
            }
        }
        let [z1, z2, z3] = observer.state();
        [z1 - y(10_000), z2 - speed, z3]
    }

    #[test]
    fn a_late_sample_is_compared_with_the_estimate_of_its_time() {
        // Noiseless samples 5 periods old at 0.5 m/s: read as new they put the position
        // estimate about 2.5 mm behind; compared with the estimate of their time, not.
        let late = glide(5, false);
        let compensated = glide(5, true);
        assert!(late[0] < -1e-3, "uncompensated error {late:?}");
        assert!(
            compensated[0].abs() < 1e-4,
            "compensated error {compensated:?} (uncompensated {late:?})"
        );
        assert!(compensated[1].abs() < 1e-4 && compensated[2].abs() < 1e-3);
    }

    #[test]
    fn one_long_prediction_equals_many_short_ones() {
        let mut a = Covariance::new(noise(1e-4, Some(1e-6)), 1e-3);
        let mut b = a;
        a.predict(250);
        for _ in 0..250 {
            b.predict(1);
        }
        for (ra, rb) in a.matrix().iter().zip(b.matrix()) {
            for (x, y) in ra.iter().zip(rb) {
                assert!((x - y).abs() <= 1e-9 * x.abs().max(1e-12), "{x} {y}");
            }
        }
    }
}
