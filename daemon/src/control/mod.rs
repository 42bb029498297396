//! Control laws: LESO, SMADRC, the fuzzy tuner, FSMADRC and the PID / CFLC / LADRC baselines
//! (paper sections 3 and 5).
//!
//! Every controller is a small state machine over the nine channels behind [`Controller`]:
//! `reset` from a measured state (bumpless), `step` once per tick. No I/O, no allocation per
//! step, and nothing that can panic on a finite input.

use ipc_types::CHANNELS;

use crate::reference::ReferenceSample;

/// What the controller measures each tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Measurement {
    /// `q` (m, rad).
    pub q: [f64; CHANNELS],
    /// `q'` (m/s, rad/s). The ADRC family uses only `q`; PID and CFLC may use it for the
    /// error derivative.
    pub qd: [f64; CHANNELS],
}

/// Per-channel internals for telemetry: observer states and the gains chosen this tick
/// (zero where a controller has none).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Diagnostics {
    pub z1: [f64; CHANNELS],
    pub z2: [f64; CHANNELS],
    pub z3: [f64; CHANNELS],
    pub k: [f64; CHANNELS],
    pub w_o: [f64; CHANNELS],
}

/// The result of one step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlOutput {
    /// Generalized force per channel (N, N m), within the controller's output limits.
    pub u: [f64; CHANNELS],
    pub diagnostics: Diagnostics,
}

/// A step refused because an input was not finite. The controller's state is unchanged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("non-finite {what} on channel {channel}")]
pub struct NonFiniteInput {
    pub what: &'static str,
    pub channel: usize,
}

/// A nine-channel control law.
pub trait Controller: Send {
    /// Short name (`fsmadrc`, `pid`, ...).
    fn name(&self) -> &'static str;

    /// Re-initialises all state from a measurement and the input applied last, so that the
    /// next `step` continues without an output step (bumpless).
    fn reset(&mut self, measurement: &Measurement, u_prev: &[f64; CHANNELS]);

    /// One tick: from the measurement, the reference and the input actually applied over the
    /// last period (after saturation), returns the next input.
    fn step(
        &mut self,
        measurement: &Measurement,
        reference: &ReferenceSample,
        u_applied: &[f64; CHANNELS],
    ) -> Result<ControlOutput, NonFiniteInput>;
}
