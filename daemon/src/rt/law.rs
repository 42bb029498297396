//! One controller tick's computation from a [`PlantState`]: the same code runs over IPC and
//! in-process, so both see the same inputs in the same order and give bit-identical results.

use auvms_config::ConfigError;
use auvms_scenario::Scenario;
use ipc_types::PlantState;

use auvms_control::config::ControllerConfig;
use auvms_control::reference::{Reference, ReferenceSample};
use auvms_control::{AnyController, ControlOutput, Controller, Measurement, NonFiniteInput};

/// The configured control law and the scenario's reference.
#[derive(Debug, Clone)]
pub struct ControlLaw {
    controller: AnyController,
    reference: Reference,
    /// Sequence number of the state the controller last stepped on (or was reset from).
    last_seq: Option<u64>,
}

/// What a tick computed.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LawOutput {
    pub reference: ReferenceSample,
    pub output: ControlOutput,
}

/// The measurement in `state`, `periods` after the previous one.
fn measurement(state: &PlantState, periods: u32) -> Measurement {
    Measurement {
        q: state.q,
        qd: state.qd,
        periods,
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
            last_seq: None,
        })
    }

    pub fn controller(&self) -> &AnyController {
        &self.controller
    }

    /// Re-initialises the controller from `state` (bumpless: from the measured state and the
    /// force the plant applied last).
    pub fn reset(&mut self, state: &PlantState) {
        self.controller
            .reset(&measurement(state, 1), &state.u_applied);
        self.last_seq = Some(state.header.seq);
    }

    /// Picks up again after an outage within the run, from `state` (see
    /// [`Controller::resume`]).
    pub fn resume(&mut self, state: &PlantState) {
        self.controller
            .resume(&measurement(state, 1), &state.u_applied);
        self.last_seq = Some(state.header.seq);
    }

    /// The command answering `state`. States the loop missed since the last step count as
    /// periods over which the plant held the input it reports in `u_applied`.
    pub fn step(&mut self, state: &PlantState) -> Result<LawOutput, NonFiniteInput> {
        let reference = self.reference.sample(reference_time_s(state));
        let seq = state.header.seq;
        let periods = self
            .last_seq
            .filter(|&last| seq > last)
            .map_or(1, |last| u32::try_from(seq - last).unwrap_or(u32::MAX));
        let output =
            self.controller
                .step(&measurement(state, periods), &reference, &state.u_applied)?;
        self.last_seq = Some(seq);
        Ok(LawOutput { reference, output })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_types::CHANNELS;

    const PERIOD_NS: u64 = 1_000_000;
    /// Every channel glides at this rate, no force applied: the total disturbance is zero.
    const RATE: f64 = 0.2;

    fn gliding(seq: u64) -> PlantState {
        let t = seq as f64 * PERIOD_NS as f64 * 1e-9;
        PlantState {
            q: [RATE * t; CHANNELS],
            qd: [RATE; CHANNELS],
            ..PlantState::at_rest(1, seq, PERIOD_NS, 0)
        }
    }

    /// The disturbance estimates after stepping on states `1..=last`, skipping `missed`.
    fn estimates(last: u64, missed: &[u64]) -> [f64; CHANNELS] {
        let scenario = auvms_scenario::load_scenario("task1").unwrap();
        let mut law = ControlLaw::new(&ControllerConfig::default(), &scenario).unwrap();
        law.reset(&gliding(0));
        let mut z3 = [0.0; CHANNELS];
        for seq in (1..=last).filter(|s| !missed.contains(s)) {
            z3 = law.step(&gliding(seq)).unwrap().output.diagnostics.z3;
        }
        z3
    }

    #[test]
    fn states_the_loop_missed_count_as_periods_the_observers_predict_across() {
        const WARM_UP: u64 = 600;
        let steady = estimates(WARM_UP + 3, &[]);
        let with_gap = estimates(WARM_UP + 3, &[WARM_UP + 1, WARM_UP + 2]);
        for i in 0..CHANNELS {
            assert!(
                (with_gap[i] - steady[i]).abs() < 1e-3,
                "channel {i}: z3 {} after the gap, {} without",
                with_gap[i],
                steady[i]
            );
        }
    }
}
