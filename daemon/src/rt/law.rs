//! One controller tick's computation from a [`PlantState`]: the same code runs over IPC and
//! in-process, so both see the same inputs in the same order and give bit-identical results.

use ipc_types::scenario::Scenario;
use ipc_types::{ConfigError, PlantState};

use crate::control::config::ControllerConfig;
use crate::control::{AnyController, ControlOutput, Controller, Measurement, NonFiniteInput};
use crate::reference::{Reference, ReferenceSample};

/// The configured control law and the scenario's reference.
#[derive(Debug, Clone)]
pub struct ControlLaw {
    controller: AnyController,
    reference: Reference,
}

/// What a tick computed.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LawOutput {
    pub reference: ReferenceSample,
    pub output: ControlOutput,
}

fn measurement(state: &PlantState) -> Measurement {
    Measurement {
        q: state.q,
        qd: state.qd,
    }
}

/// The reference time of a state: its simulated time.
pub fn reference_time_s(state: &PlantState) -> f64 {
    state.sim_time_ns as f64 * 1e-9
}

impl ControlLaw {
    pub fn new(config: &ControllerConfig, scenario: &Scenario) -> Result<Self, ConfigError> {
        Ok(Self {
            controller: AnyController::from_config(config, &scenario.actuator_limits)?,
            reference: Reference::new(scenario.reference.clone()),
        })
    }

    pub fn controller(&self) -> &AnyController {
        &self.controller
    }

    /// Re-initialises the controller from `state` (bumpless: from the measured state and the
    /// force the plant applied last).
    pub fn reset(&mut self, state: &PlantState) {
        self.controller.reset(&measurement(state), &state.u_applied);
    }

    /// The command answering `state`.
    pub fn step(&mut self, state: &PlantState) -> Result<LawOutput, NonFiniteInput> {
        let reference = self.reference.sample(reference_time_s(state));
        let output = self
            .controller
            .step(&measurement(state), &reference, &state.u_applied)?;
        Ok(LawOutput { reference, output })
    }
}
