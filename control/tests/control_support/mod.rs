//! Shared pieces of the control tests: a nine-channel double-integrator plant and a closed-loop
//! runner.
#![allow(dead_code)]

use auvms_control::reference::ReferenceSample;
use auvms_control::CHANNELS;
use auvms_control::{ControlOutput, Controller, Measurement, NonFiniteInput};

/// The loop's sample period, s.
pub const H: f64 = 1e-3;

/// Nine independent `y'' = b u + d` channels, advanced exactly over one period with the input
/// and the disturbance held (zero-order hold), like the real plant between two commands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DoubleIntegrator {
    pub b: [f64; CHANNELS],
    pub q: [f64; CHANNELS],
    pub qd: [f64; CHANNELS],
    /// Actuator limits, |u| <= limit.
    pub limits: [f64; CHANNELS],
}

impl DoubleIntegrator {
    pub fn at_rest(b: [f64; CHANNELS], q: [f64; CHANNELS], limits: [f64; CHANNELS]) -> Self {
        Self {
            b,
            q,
            qd: [0.0; CHANNELS],
            limits,
        }
    }

    pub fn measure(&self) -> Measurement {
        Measurement::next(self.q, self.qd)
    }

    /// Saturates the command as an actuator would, applies it with the disturbance
    /// (acceleration units) for one period, and returns what was applied.
    pub fn advance(
        &mut self,
        command: &[f64; CHANNELS],
        disturbance: &[f64; CHANNELS],
    ) -> [f64; CHANNELS] {
        let mut applied = [0.0; CHANNELS];
        for i in 0..CHANNELS {
            applied[i] = command[i].clamp(-self.limits[i], self.limits[i]);
            let acc = self.b[i] * applied[i] + disturbance[i];
            self.q[i] += self.qd[i] * H + 0.5 * acc * H * H;
            self.qd[i] += acc * H;
        }
        applied
    }
}

/// A reference holding `pos` at rest.
pub fn hold(pos: [f64; CHANNELS]) -> ReferenceSample {
    ReferenceSample {
        pos,
        vel: [0.0; CHANNELS],
        acc: [0.0; CHANNELS],
    }
}

/// Runs `steps` ticks: measure, step the controller with the input applied last tick, apply.
/// `disturbance(k)` is the acceleration disturbance over tick `k`; `observe` sees every tick's
/// plant (after the tick) and controller output.
pub fn run(
    controller: &mut impl Controller,
    plant: &mut DoubleIntegrator,
    reference: &ReferenceSample,
    u_applied: &mut [f64; CHANNELS],
    steps: usize,
    disturbance: impl Fn(usize) -> [f64; CHANNELS],
    mut observe: impl FnMut(usize, &DoubleIntegrator, &ControlOutput),
) -> Result<(), NonFiniteInput> {
    for k in 0..steps {
        let out = controller.step(&plant.measure(), reference, u_applied)?;
        *u_applied = plant.advance(&out.u, &disturbance(k));
        observe(k, plant, &out);
    }
    Ok(())
}
