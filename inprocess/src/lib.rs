//! Plant and controller in one process, no IPC, no sleeping: the entry point for tests, tuning
//! and sweeps.
//!
//! The controller is the daemon's own tick ([`ControllerTick`]: state checks, law, command
//! guard, the graded fail-safe after `stale_after_ticks` refused states), and the plant builds the same
//! [`PlantState`](ipc_types::PlantState) message the plant process publishes, in the order of
//! lockstep over IPC, so a lockstep run over iceoryx2 gives a bit-identical trajectory:
//!
//! ```text
//! state 0 = initial snapshot (the tick resets the law from it)
//! for k in 0..=N:  u_k = tick(state k);  if k < N: state k+1 = plant.step(u_k)
//! ```
//!
//! The record of a run is the [`Telemetry`] the daemon would have published, built by the same
//! function ([`tick::telemetry`]).

use auvms_config::ConfigError;
use auvms_daemon::config::DaemonConfig;
use auvms_daemon::rt::boundary::StateChecks;
use auvms_daemon::rt::law::ControlLaw;
use auvms_daemon::rt::tick::{self, ControllerTick};
use auvms_plant::state::{state_message, StateStamp};
use auvms_runtime::clock::{Clock, MonotonicClock};
use auvms_scenario::Scenario;
use auvms_sensors::SensorModel;
use ipc_types::{Telemetry, TickTiming, CHANNELS};
use plant_sim::params::ModelParams;
use plant_sim::{SimError, Simulator};

use auvms_control::config::ControllerConfig;

/// The run id the in-process plant stamps on its states.
pub const IN_PROCESS_RUN_ID: u64 = 1;

/// Why an in-process run could not start.
#[derive(Debug, thiserror::Error)]
pub enum InProcessError {
    #[error("simulator: {0}")]
    Sim(#[from] SimError),
    #[error("controller config: {0}")]
    Controller(#[from] ConfigError),
}

/// Runs `scenario` with the plant `model` under the controller `controller`, and returns the
/// telemetry of every tick: `N + 1` records for a scenario of `N` periods, tick k answering
/// state k.
///
/// The state bounds and `stale_after_ticks` are the daemon's embedded defaults, as a lockstep
/// run without `--config` uses them. A refused state is a tick without a fresh state, as in the
/// daemon: the plant holds the last command until the tick goes SAFE (zero force). Each
/// record's `timing.compute_ns` is the wall time of its tick; publish times are 0 (nothing is
/// published).
pub fn run(
    model: &ModelParams,
    scenario: &Scenario,
    controller: &ControllerConfig,
) -> Result<Vec<Telemetry>, InProcessError> {
    run_law(
        model,
        scenario,
        controller,
        ControlLaw::new(controller, scenario)?,
    )
}

/// Per channel `k` (1/s) and `w_o` (rad/s).
pub type RestingGains = ([f64; CHANNELS], [f64; CHANNELS]);

/// The `k` and `w_o` per channel that FSMADRC, as `controller` sets it up on `scenario` (its
/// sensor suite included), reports while its tuner rests; `None` for the other laws.
pub fn tuner_resting(
    controller: &ControllerConfig,
    scenario: &Scenario,
) -> Result<Option<RestingGains>, InProcessError> {
    Ok(ControlLaw::new(controller, scenario)?
        .controller()
        .tuner_resting())
}

/// [`run`] with the laws set up for the scenario's sensors by `policy` instead of the shipped
/// one (for comparing policies; without `[sensors]` the policy has no effect).
pub fn run_with_sensing_policy(
    model: &ModelParams,
    scenario: &Scenario,
    controller: &ControllerConfig,
    policy: &auvms_control::sensing::SensingPolicy,
) -> Result<Vec<Telemetry>, InProcessError> {
    let law = ControlLaw::with_sensing_policy(controller, scenario, policy)?;
    run_law(model, scenario, controller, law)
}

/// [`run`] with the laws `law` (built from `controller` on `scenario`).
fn run_law(
    model: &ModelParams,
    scenario: &Scenario,
    controller: &ControllerConfig,
    law: ControlLaw,
) -> Result<Vec<Telemetry>, InProcessError> {
    let mut sim = Simulator::new(model, scenario)?;
    let daemon = DaemonConfig::embedded()?;
    let period_ns = (sim.period_s() * 1e9).round() as u64;
    let checks = StateChecks {
        bounds: daemon.state_bounds.clone(),
        period_ns,
    };
    let mut tick = ControllerTick::with_law(
        law,
        controller,
        scenario,
        checks,
        daemon.failsafe_settings(),
        daemon.failsafe.safe_command,
    )?;
    tick.start_run();
    let clock = MonotonicClock::new();
    let last_seq = (scenario.duration_s / sim.period_s()).round() as u64;
    let mut records = Vec::with_capacity(last_seq as usize + 1);

    // The plant process builds the same sensors from the same scenario (`auvms_plant::process`).
    let mut sensors = SensorModel::new(scenario.sensors.as_ref(), scenario.seed, period_ns);
    let mut u = [0.0; CHANNELS];
    let mut thrusters = [0.0; ipc_types::MAX_THRUSTERS];
    let mut stale_ticks = 0;
    for seq in 0..=last_seq {
        if seq > 0 {
            sim.step_with_thrusters(&u, &thrusters);
        }
        let stamp = StateStamp {
            run_id: IN_PROCESS_RUN_ID,
            seq,
            publish_time_ns: 0,
            last_round_trip_ns: 0,
            last_command_age_ns: u64::MAX,
            flags: 0,
            // The tick reads no announcement: the set-up is one by construction here.
            announced: ipc_types::PlantAnnouncement::default(),
        };
        let state = state_message(&sim.snapshot().into(), &stamp, &mut sensors);
        let started = clock.now_ns();
        let command = match tick.on_state(&state) {
            Ok(out) => Some((out.law.output.u, out.actuators.thruster_commands)),
            Err(_) => {
                stale_ticks += 1;
                // The tick's time on the simulated clock.
                tick.without_state(seq * period_ns)
                    .map(|out| (out.law.output.u, out.actuators.thruster_commands))
            }
        };
        let compute_ns = clock.now_ns() - started;
        if let Some(command) = command {
            (u, thrusters) = command;
        }
        let timing = TickTiming {
            compute_ns,
            stale_ticks,
            ..TickTiming::default()
        };
        records.push(tick::telemetry(
            IN_PROCESS_RUN_ID,
            seq,
            0,
            tick.current(),
            &timing,
        ));
    }
    Ok(records)
}
