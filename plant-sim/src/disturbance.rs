//! The other disturbance `tau_o` of eq. (9): generalized forces in q-coordinates added to the
//! applied input, sinusoids (evaluated at every integration stage) plus white noise through
//! a first-order low-pass per channel (advanced once per period, exact discretisation
//! `x <- a x + std sqrt(1 - a^2) N(0, 1)`, `a = exp(-2 pi f_c h)`, so `std` is stationary).

use auvms_scenario::random::{self, Stream};
use auvms_scenario::{DisturbanceSpec, Sinusoid};
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::dynamics::{Vector9, DOF};

/// `tau_o` over a run.
#[derive(Debug, Clone, PartialEq)]
pub struct OtherDisturbance {
    sinusoids: Vec<Sinusoid>,
    noise: Vector9,
    noise_decay: f64,
    noise_gain: [f64; DOF],
    rng: Xoshiro256PlusPlus,
}

impl OtherDisturbance {
    /// `step_s` is the control period, `seed` the run's (drawn on its [`Stream::Disturbance`]).
    pub fn new(spec: &DisturbanceSpec, step_s: f64, seed: u64) -> Self {
        let (decay, gain) = match &spec.noise {
            Some(n) => {
                let a = (-std::f64::consts::TAU * n.bandwidth_hz * step_s).exp();
                (a, n.std.map(|s| s * (1.0 - a * a).sqrt()))
            }
            None => (0.0, [0.0; DOF]),
        };
        Self {
            sinusoids: spec.sinusoids.clone(),
            noise: Vector9::zeros(),
            noise_decay: decay,
            noise_gain: gain,
            rng: random::stream(seed, Stream::Disturbance),
        }
    }

    /// Moves the band-limited noise one period on.
    pub fn advance(&mut self) {
        for i in 0..DOF {
            if self.noise_gain[i] != 0.0 {
                let normal: f64 = StandardNormal.sample(&mut self.rng);
                self.noise[i] = self.noise_decay * self.noise[i] + self.noise_gain[i] * normal;
            }
        }
    }

    /// `tau_o(t)`, N and N m.
    pub fn at(&self, time_s: f64) -> Vector9 {
        let mut tau = self.noise;
        for s in &self.sinusoids {
            tau[s.channel] +=
                s.amplitude * (std::f64::consts::TAU * s.frequency_hz * time_s + s.phase_rad).sin();
        }
        tau
    }
}
