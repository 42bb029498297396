//! What PID and CFLC read position and rate through under a sensor suite: one Kalman observer
//! per channel (the ADRC laws' observer, its `z3` unused) and the jump smoothing, as the
//! suite's design sets them up ([`crate::sensing::baseline_suite`]). Without a suite the laws
//! read the measured `q` as it comes.

use crate::adrc::JumpSmoothing;
use crate::observer::{observe, reset_all, resume_all, Observer};
use crate::reference::ReferenceSample;
use crate::{FilteredDerivative, Measurement, CHANNELS};

/// The measurement filter of PID and CFLC (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Prefilter {
    observers: [Observer; CHANNELS],
    jumps: JumpSmoothing,
}

impl Prefilter {
    pub fn new(observers: [Observer; CHANNELS], jumps: JumpSmoothing) -> Self {
        Self { observers, jumps }
    }

    /// Starts on `measurement` at a run's start, `u_prev` the force applied last.
    pub fn reset(&mut self, measurement: &Measurement, u_prev: &[f64; CHANNELS]) {
        reset_all(&mut self.observers, &measurement.q, u_prev);
        self.jumps.restart();
    }

    /// Re-seats on `measurement` after an outage or at a take-over, keeping what the observers
    /// learnt of the disturbance.
    pub fn resume(&mut self, measurement: &Measurement, u_applied: &[f64; CHANNELS]) {
        resume_all(&mut self.observers, measurement, u_applied);
    }

    /// The position and rate estimates the law reads after `measurement`, `u_applied` the force
    /// applied over the last period: the observers corrected on fresh samples and predicted
    /// through held ones, the position jumps the noise does not explain held back.
    pub fn step(
        &mut self,
        measurement: &Measurement,
        reference: &ReferenceSample,
        u_applied: &[f64; CHANNELS],
    ) -> ([f64; CHANNELS], [f64; CHANNELS]) {
        let observed = observe(&mut self.observers, measurement, u_applied);
        let seen = self
            .jumps
            .step_all(&observed, measurement.periods, &reference.pos);
        self.jumps.step_taken();
        (seen.map(|z| z[0]), seen.map(|z| z[1]))
    }
}

/// What a PID-like law re-seats at a resume or a take-over: its derivative filters on the
/// measurement, and the measurement filter (if any) keeping what it learnt.
pub(crate) fn resume(
    rates: &mut [FilteredDerivative; CHANNELS],
    filter: &mut Option<Prefilter>,
    measurement: &Measurement,
    u_applied: &[f64; CHANNELS],
) {
    FilteredDerivative::reseat_all(rates, measurement);
    if let Some(filter) = filter {
        filter.resume(measurement, u_applied);
    }
}

/// What a law with the measurement filter `filter` reads after `measurement`: the filter's
/// position and rate estimates under a sensor suite, the measured `q` (and no rate) without.
pub(crate) fn read(
    filter: &mut Option<Prefilter>,
    measurement: &Measurement,
    reference: &ReferenceSample,
    u_applied: &[f64; CHANNELS],
) -> ([f64; CHANNELS], Option<[f64; CHANNELS]>) {
    match filter {
        Some(filter) => {
            let (z1, z2) = filter.step(measurement, reference, u_applied);
            (z1, Some(z2))
        }
        None => (measurement.q, None),
    }
}
