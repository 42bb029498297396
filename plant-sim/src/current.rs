//! The ocean current (paper eq. 5): speed, heading and elevation, each a bounded first-order
//! Gauss-Markov process about its mean, advanced once per control period with the exact
//! discretisation `x <- m + exp(-mu h)(x - m) + sigma sqrt(1 - exp(-2 mu h)) N(0, 1)`, then
//! clamped to `[m - bound, m + bound]` (speed also to >= 0).
//!
//! The bodies see the process through a first-order lag of `smoothing_s`
//! (`auvms_scenario::CurrentGaussMarkov`): without it the water's acceleration would be white
//! noise whose size grows as `1 / sqrt(h)`. The simulator holds the velocity over each period for the drag, and the water's
//! acceleration across it, `(v[k+1] - v[k]) / h`, for the force accelerating water puts on
//! the bodies (`crate::dynamics`): the process is drawn one period ahead.
//!
//! Conventions (`auvms_scenario::CurrentSpec`): the NED velocity is
//! `V [cos(el) cos(hd), cos(el) sin(hd), sin(el)]`, heading the direction the water flows
//! towards, clockwise from north, elevation positive down.

use auvms_scenario::random::{self, Stream};
use auvms_scenario::{CurrentSpec, GaussMarkov};
use nalgebra::Vector3;
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

/// One bounded Gauss-Markov state, pre-discretised for a fixed step.
#[derive(Debug, Clone, PartialEq)]
struct GaussMarkovState {
    mean: f64,
    value: f64,
    decay: f64,
    noise_gain: f64,
    lower: f64,
    upper: f64,
}

impl GaussMarkovState {
    fn new(mean: f64, g: &GaussMarkov, step_s: f64, floor: f64) -> Self {
        let decay = (-g.mu_per_s * step_s).exp();
        Self {
            mean,
            value: mean,
            decay,
            noise_gain: g.sigma * (1.0 - decay * decay).sqrt(),
            lower: (mean - g.bound).max(floor),
            upper: mean + g.bound,
        }
    }

    fn advance(&mut self, rng: &mut Xoshiro256PlusPlus) {
        let normal: f64 = StandardNormal.sample(rng);
        let next = self.mean + self.decay * (self.value - self.mean) + self.noise_gain * normal;
        self.value = next.clamp(self.lower, self.upper);
    }
}

/// The current over a run.
#[derive(Debug, Clone, PartialEq)]
pub struct OceanCurrent {
    /// `[speed m/s, heading deg, elevation deg]` over this period.
    polar: [f64; 3],
    /// Its NED velocity, formed once per period: the simulator asks for it twice a period
    /// and it costs two `sin_cos`.
    velocity_ned_m_s: Vector3<f64>,
    /// The same over the next period (the random states hold it).
    next_polar: [f64; 3],
    next_velocity_ned_m_s: Vector3<f64>,
    /// The control period, s.
    step_s: f64,
    /// The share of the gap to the Gauss-Markov velocity the lag closes per period,
    /// `1 - exp(-h / smoothing_s)` (1 without a lag).
    smoothing_gain: f64,
    /// The Gauss-Markov velocity before the lag, NED, m/s.
    raw_velocity_ned_m_s: Vector3<f64>,
    random: Option<[GaussMarkovState; 3]>,
    rng: Xoshiro256PlusPlus,
}

impl OceanCurrent {
    /// Starts at the means; `step_s` is the control period, `seed` the run's (drawn on its
    /// [`Stream::Current`]).
    pub fn new(spec: &CurrentSpec, step_s: f64, seed: u64) -> Self {
        let random = spec.gauss_markov.as_ref().map(|gm| {
            [
                GaussMarkovState::new(spec.speed_m_s, &gm.speed, step_s, 0.0),
                GaussMarkovState::new(spec.heading_deg, &gm.heading, step_s, f64::NEG_INFINITY),
                GaussMarkovState::new(spec.elevation_deg, &gm.elevation, step_s, f64::NEG_INFINITY),
            ]
        });
        let polar = [spec.speed_m_s, spec.heading_deg, spec.elevation_deg];
        let velocity = polar_to_ned(polar[0], polar[1], polar[2]);
        let smoothing_gain = match &spec.gauss_markov {
            Some(gm) if gm.smoothing_s > 0.0 => -(-step_s / gm.smoothing_s).exp_m1(),
            _ => 1.0,
        };
        let mut current = Self {
            polar,
            velocity_ned_m_s: velocity,
            next_polar: polar,
            next_velocity_ned_m_s: velocity,
            step_s,
            smoothing_gain,
            raw_velocity_ned_m_s: velocity,
            random,
            rng: random::stream(seed, Stream::Current),
        };
        current.draw_next();
        current
    }

    /// Moves the random states one period on, into the next period's values (nothing when
    /// the current is constant).
    fn draw_next(&mut self) {
        if let Some(states) = &mut self.random {
            for s in states.iter_mut() {
                s.advance(&mut self.rng);
            }
            self.next_polar = [states[0].value, states[1].value, states[2].value];
            self.raw_velocity_ned_m_s =
                polar_to_ned(self.next_polar[0], self.next_polar[1], self.next_polar[2]);
            self.next_velocity_ned_m_s +=
                self.smoothing_gain * (self.raw_velocity_ned_m_s - self.next_velocity_ned_m_s);
        }
    }

    /// Moves one period on.
    pub fn advance(&mut self) {
        self.polar = self.next_polar;
        self.velocity_ned_m_s = self.next_velocity_ned_m_s;
        self.draw_next();
    }

    /// `[speed m/s, heading deg, elevation deg]` of the Gauss-Markov process now (before the
    /// lag).
    pub fn polar(&self) -> [f64; 3] {
        self.polar
    }

    /// The water's velocity in NED over this period, m/s.
    pub fn velocity_ned_m_s(&self) -> Vector3<f64> {
        self.velocity_ned_m_s
    }

    /// The water's acceleration in NED across this period, `(v[k+1] - v[k]) / h`, m/s^2.
    pub fn acceleration_ned_m_s2(&self) -> Vector3<f64> {
        (self.next_velocity_ned_m_s - self.velocity_ned_m_s) / self.step_s
    }
}

/// `V [cos(el) cos(hd), cos(el) sin(hd), sin(el)]`.
fn polar_to_ned(speed_m_s: f64, heading_deg: f64, elevation_deg: f64) -> Vector3<f64> {
    let (sh, ch) = heading_deg.to_radians().sin_cos();
    let (se, ce) = elevation_deg.to_radians().sin_cos();
    speed_m_s * Vector3::new(ce * ch, ce * sh, se)
}
