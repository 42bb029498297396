//! The observer of each channel, and the observation stage over the nine.
//!
//! Under perfect sensing every channel's observer is the paper's [`Leso`] (eq. 26-29); under a
//! sensor suite it is the [`KalmanObserver`], the same model corrected with the gains of the
//! sensor's noise ([`crate::kalman`]). Both are [`Estimator`]s. Each tick a fresh sample
//! corrects the observer (then the rate sensor, where rates are measured and the observer
//! weighs them), and a sample the sensor held only lets it predict.

use fsmadrc::{Estimator, Leso};

use crate::kalman::KalmanObserver;
use crate::{Measurement, CHANNELS};

/// One channel's observer.
// Held by value in the real-time state (and copied to undo a refused step): boxing the
// larger variant would put it behind a pointer and allocate at set-up.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Observer {
    /// The paper's LESO (perfect sensing).
    Leso(Leso),
    /// The Kalman-corrected LESO (under a sensor suite).
    Kalman(KalmanObserver),
}

macro_rules! dispatch {
    ($self:expr, $o:ident => $body:expr) => {
        match $self {
            Observer::Leso($o) => $body,
            Observer::Kalman($o) => $body,
        }
    };
}

impl Observer {
    /// A measured rate taken with the position just corrected on, `interval_periods` the
    /// interval that correction spanned: the Kalman observer weighs it
    /// ([`KalmanObserver::correct_rate`]); the LESO reads positions only and ignores it.
    pub fn correct_rate(&mut self, y_dot: f64, interval_periods: u32) {
        if let Self::Kalman(observer) = self {
            observer.correct_rate(y_dot, interval_periods);
        }
    }
}

impl Estimator for Observer {
    fn state(&self) -> [f64; 3] {
        dispatch!(self, o => o.state())
    }

    fn sample_period(&self) -> f64 {
        dispatch!(self, o => o.sample_period())
    }

    fn b0(&self) -> f64 {
        dispatch!(self, o => o.b0())
    }

    fn set_b0(&mut self, b0: f64) {
        dispatch!(self, o => o.set_b0(b0))
    }

    fn bandwidth(&self) -> f64 {
        dispatch!(self, o => o.bandwidth())
    }

    fn set_bandwidth(&mut self, w_o: f64) {
        dispatch!(self, o => o.set_bandwidth(w_o))
    }

    fn uncorrected_periods(&self) -> u32 {
        dispatch!(self, o => o.uncorrected_periods())
    }

    fn predicted(&self, u_applied: f64, periods: u32) -> [f64; 3] {
        dispatch!(self, o => o.predicted(u_applied, periods))
    }

    fn update(&mut self, y: f64, u_applied: f64, periods: u32) -> [f64; 3] {
        dispatch!(self, o => o.update(y, u_applied, periods))
    }

    fn predict(&mut self, u_applied: f64, periods: u32) -> [f64; 3] {
        dispatch!(self, o => o.predict(u_applied, periods))
    }

    fn reset(&mut self, y: f64, u_prev: f64) {
        dispatch!(self, o => o.reset(y, u_prev))
    }

    fn resume(&mut self, y: f64, y_dot: f64, u_applied: f64) {
        dispatch!(self, o => o.resume(y, y_dot, u_applied))
    }

    fn take_over(&mut self, y: f64, y_dot: f64, u_applied: f64, z3: f64) {
        dispatch!(self, o => o.take_over(y, y_dot, u_applied, z3))
    }
}

/// What the observers made of one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Observed {
    /// `[z1, z2, z3]` per channel after the tick.
    pub z: [[f64; 3]; CHANNELS],
    /// Per channel the predicted position a fresh sample corrected (`None` when the sample was
    /// held), from which the jump smoothing reads the correction's step.
    pub prior: [Option<f64>; CHANNELS],
}

/// One tick of every observer: channel `i`'s corrected with `q_i` (and then the measured rate,
/// where rates are measured) when `q_i` is fresh, predicted otherwise, with the input `u`
/// (as the observers model it) held over the measurement's `periods`.
pub(crate) fn observe(
    observers: &mut [Observer; CHANNELS],
    measurement: &Measurement,
    u: &[f64; CHANNELS],
) -> Observed {
    let periods = measurement.periods;
    let mut observed = Observed {
        z: [[0.0; 3]; CHANNELS],
        prior: [None; CHANNELS],
    };
    for (i, observer) in observers.iter_mut().enumerate() {
        observed.z[i] = if measurement.is_fresh(i) {
            observed.prior[i] = Some(observer.predicted(u[i], periods)[0]);
            let interval = observer
                .uncorrected_periods()
                .saturating_add(periods.max(1));
            observer.update(measurement.q[i], u[i], periods);
            if measurement.rates_measured {
                observer.correct_rate(measurement.qd[i], interval);
            }
            observer.state()
        } else {
            observer.predict(u[i], periods)
        };
    }
    observed
}

/// Bumpless start of every observer from the measured `q` and the input applied last, `u_prev`
/// (see [`Estimator::reset`]).
pub(crate) fn reset_all(
    observers: &mut [Observer; CHANNELS],
    q: &[f64; CHANNELS],
    u_prev: &[f64; CHANNELS],
) {
    for (i, observer) in observers.iter_mut().enumerate() {
        observer.reset(q[i], u_prev[i]);
    }
}

/// Re-seats every observer on the measurement, keeping its disturbance estimate (see
/// [`Estimator::resume`]).
pub(crate) fn resume_all(
    observers: &mut [Observer; CHANNELS],
    measurement: &Measurement,
    u_applied: &[f64; CHANNELS],
) {
    for (i, observer) in observers.iter_mut().enumerate() {
        let y_dot = seat_rate(observer, measurement, i);
        observer.resume(measurement.q[i], y_dot, u_applied[i]);
    }
}

/// The rate to re-seat channel `i` on: the measured one, or the estimate when rates are not
/// measured.
pub(crate) fn seat_rate(observer: &Observer, measurement: &Measurement, i: usize) -> f64 {
    if measurement.rates_measured {
        measurement.qd[i]
    } else {
        observer.state()[1]
    }
}
