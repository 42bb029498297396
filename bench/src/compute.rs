//! The compute step: how long one nine-channel controller step and one plant step take,
//! in-process, on the closed loop of Task I (so the fuzzy tuner, the saturation and the
//! observers see the inputs they see in a real run), timed with `CLOCK_MONOTONIC` around each
//! call.

use auvms_config::ConfigError;
use auvms_control::reference::Reference;
use auvms_control::{AnyController, Controller, ControllerConfig, ControllerKind, Measurement};
use auvms_runtime::clock::monotonic_now_ns;
use auvms_scenario::load_scenario;
use hdrhistogram::Histogram;
use plant_sim::{default_model, SimError, Simulator};

use super::figure::{latency_histogram, record};

/// The scenario the loop follows.
const SCENARIO: &str = "task1";

/// Why a compute run could not start.
#[derive(Debug, thiserror::Error)]
pub enum ComputeError {
    #[error("scenario {SCENARIO}: {0}")]
    Scenario(#[from] ConfigError),
    #[error("plant: {0}")]
    Plant(#[from] SimError),
    #[error("{kind} stopped at step {step}: {cause}")]
    Diverged {
        kind: ControllerKind,
        step: usize,
        cause: String,
    },
}

/// Step times, ns.
pub struct ComputeRun {
    /// One histogram per controller, in [`ControllerKind::ALL`] order.
    pub controllers: Vec<(ControllerKind, Histogram<u64>)>,
    /// One RK4 plant period, over all the controllers' runs.
    pub plant_step: Histogram<u64>,
}

/// Closes the loop for `steps` control periods per controller, on the calling thread.
pub fn run(steps: usize) -> Result<ComputeRun, ComputeError> {
    let scenario = load_scenario(SCENARIO)?;
    let model = default_model();
    let reference = Reference::new(scenario.reference.clone());
    let mut plant_step = latency_histogram();
    let mut controllers = Vec::new();
    for kind in ControllerKind::ALL {
        let mut plant = Simulator::new(&model, &scenario)?;
        let config = ControllerConfig {
            b0: plant.nominal_b0(),
            ..ControllerConfig::default_for(kind)
        };
        let mut controller = AnyController::from_config(&config, &scenario.actuator_limits)?;
        let start = plant.snapshot();
        controller.reset(&Measurement::next(start.q, start.qd), &start.u_applied);
        let mut controller_step = latency_histogram();
        for step in 0..steps {
            let state = plant.snapshot();
            let measurement = Measurement::next(state.q, state.qd);
            let target = reference.sample(state.time_s);

            let t0 = monotonic_now_ns();
            let output = controller.step(&measurement, &target, &state.u_applied);
            let t1 = monotonic_now_ns();
            let output = output.map_err(|e| ComputeError::Diverged {
                kind,
                step,
                cause: e.to_string(),
            })?;
            plant.step(&output.u);
            let t2 = monotonic_now_ns();

            record(&mut controller_step, t1 - t0);
            record(&mut plant_step, t2 - t1);
            if plant.diverged() {
                return Err(ComputeError::Diverged {
                    kind,
                    step,
                    cause: "the plant state diverged".into(),
                });
            }
        }
        controllers.push((kind, controller_step));
    }
    Ok(ComputeRun {
        controllers,
        plant_step,
    })
}
