//! Plant and controller in one process, no IPC, no sleeping: the entry point for tests, tuning
//! and sweeps.
//!
//! The order of operations is exactly lockstep's over IPC (the plant builds the same
//! [`PlantState`](ipc_types::PlantState) message, the controller runs the same
//! [`ControlLaw`]), so a lockstep run over iceoryx2 gives a bit-identical trajectory:
//!
//! ```text
//! state 0 = initial snapshot; reset the controller from it
//! for k in 0..=N:  u_k = controller(state k);  if k < N: state k+1 = plant.step(u_k)
//! ```

use auvms_config::ConfigError;
use auvms_plant::state::{state_message, StateStamp};
use auvms_runtime::clock::{Clock, MonotonicClock};
use auvms_scenario::Scenario;
use hdrhistogram::Histogram;
use ipc_types::CHANNELS;
use plant_sim::params::ModelParams;
use plant_sim::{SimError, Simulator};

use auvms_control::config::ControllerConfig;
use auvms_control::reference::ReferenceSample;
use auvms_control::Diagnostics;
use auvms_daemon::rt::law::{reference_time_s, ControlLaw};
use auvms_daemon::timing::new_histogram;

/// The run id the in-process plant stamps on its states.
pub const IN_PROCESS_RUN_ID: u64 = 1;

/// One controller tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickRecord {
    /// Simulated time of the state the tick answered, s.
    pub time_s: f64,
    pub reference: ReferenceSample,
    /// Measured `q` (m, rad) and `q'` (m/s, rad/s).
    pub q: [f64; CHANNELS],
    pub qd: [f64; CHANNELS],
    /// The command computed (N, N m); the plant holds it over the next period.
    pub u: [f64; CHANNELS],
    /// Observer states and chosen gains.
    pub diagnostics: Diagnostics,
    /// The plant's true total disturbance `xi` at this state (units of `q''`).
    pub disturbance_true: [f64; CHANNELS],
    /// The controller refused the state (a non-finite input); `u` is zero then.
    pub refused: bool,
}

/// A whole in-process run.
#[derive(Debug, Clone)]
pub struct RunRecord {
    /// One record per state, `N + 1` for a scenario of `N` periods.
    pub ticks: Vec<TickRecord>,
    /// Wall time of each controller step, ns.
    pub compute_ns: Histogram<u64>,
}

/// Why an in-process run could not start.
#[derive(Debug, thiserror::Error)]
pub enum InProcessError {
    #[error("simulator: {0}")]
    Sim(#[from] SimError),
    #[error("controller config: {0}")]
    Controller(#[from] ConfigError),
}

/// Runs `scenario` with the plant `model` under the controller `controller`.
pub fn run(
    model: &ModelParams,
    scenario: &Scenario,
    controller: &ControllerConfig,
) -> Result<RunRecord, InProcessError> {
    let mut sim = Simulator::new(model, scenario)?;
    let mut law = ControlLaw::new(controller, scenario)?;
    let clock = MonotonicClock::new();
    let last_seq = (scenario.duration_s / sim.period_s()).round() as u64;
    let mut ticks = Vec::with_capacity(last_seq as usize + 1);
    let mut compute_ns = new_histogram();

    let mut u = [0.0; CHANNELS];
    for seq in 0..=last_seq {
        if seq > 0 {
            sim.step(&u);
        }
        let stamp = StateStamp {
            run_id: IN_PROCESS_RUN_ID,
            seq,
            publish_time_ns: 0,
            last_round_trip_ns: 0,
            last_command_age_ns: u64::MAX,
            flags: 0,
        };
        let state = state_message(&sim.snapshot().into(), &stamp);
        if seq == 0 {
            law.reset(&state);
        }
        let started = clock.now_ns();
        let stepped = law.step(&state);
        compute_ns.saturating_record(clock.now_ns() - started);
        let (reference, diagnostics, refused) = match stepped {
            Ok(out) => {
                u = out.output.u;
                (out.reference, out.output.diagnostics, false)
            }
            Err(_) => {
                u = [0.0; CHANNELS];
                (ReferenceSample::default(), Diagnostics::default(), true)
            }
        };
        ticks.push(TickRecord {
            time_s: reference_time_s(&state),
            reference,
            q: state.q,
            qd: state.qd,
            u,
            diagnostics,
            disturbance_true: state.disturbance_true,
            refused,
        });
    }
    Ok(RunRecord { ticks, compute_ns })
}
