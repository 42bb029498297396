//! In-process runs: the plant simulator and one controller stepped in this thread, no IPC.
//! Used by `auvms run --mode inprocess`, `auvms tune` and `auvms sweep`.
//!
//! The loop is the daemon's: at tick k the controller reads state k and the reference at t_k,
//! with the input the plant applied over the previous period, and its command is held by the
//! plant over [t_k, t_k+1). The controller is reset bumplessly from state 0 with a zero input.

use std::time::Instant;

use auvms_daemon::control::config::ControllerConfig;
use auvms_daemon::control::{AnyController, Controller, Measurement};
use auvms_daemon::reference::Reference;
use ipc_types::scenario::Scenario;
use ipc_types::{ModelParams, Telemetry, CHANNELS};
use plant_sim::Simulator;

use super::RunError;
use crate::trace::{blank_telemetry, Trace};

/// How often progress is reported, ticks.
const PROGRESS_EVERY: usize = 250;

/// One in-process run of `config` on `scenario`; `progress` gets the simulated time, s.
pub fn run(
    model: &ModelParams,
    scenario: &Scenario,
    config: &ControllerConfig,
    progress: &dyn Fn(f64),
) -> Result<Trace, RunError> {
    let failed = |reason: String| RunError::Failed {
        controller: config.kind.name().into(),
        reason,
    };
    let mut plant = Simulator::new(model, scenario).map_err(|e| failed(e.to_string()))?;
    let mut controller = AnyController::from_config(config, &scenario.actuator_limits)?;
    let reference = Reference::new(scenario.reference.clone());
    let period_s = plant.period_s();
    // States 0..=N, as the plant process publishes them.
    let ticks = (scenario.duration_s / period_s).round() as usize + 1;

    let first = plant.snapshot();
    controller.reset(
        &Measurement {
            q: first.q,
            qd: first.qd,
        },
        &[0.0; CHANNELS],
    );
    let mut records: Vec<Telemetry> = Vec::with_capacity(ticks);
    for k in 0..ticks {
        let state = plant.snapshot();
        let t_s = k as f64 * period_s;
        let sample = reference.sample(t_s);
        let measurement = Measurement {
            q: state.q,
            qd: state.qd,
        };
        let started = Instant::now();
        let output = controller
            .step(&measurement, &sample, &state.u_applied)
            .map_err(|e| failed(format!("at t = {t_s:.3} s: {e}")))?;
        let compute_ns = started.elapsed().as_nanos() as u64;
        plant.step(&output.u);

        let mut tick = blank_telemetry();
        tick.header.seq = k as u64;
        tick.state_seq = k as u64;
        tick.sim_time_ns = (t_s * 1e9).round() as u64;
        tick.reference_pos = sample.pos;
        tick.reference_vel = sample.vel;
        tick.reference_acc = sample.acc;
        tick.q = state.q;
        tick.qd = state.qd;
        tick.u = output.u;
        let d = &output.diagnostics;
        (tick.z1, tick.z2, tick.z3, tick.k, tick.w_o) = (d.z1, d.z2, d.z3, d.k, d.w_o);
        tick.disturbance_true = state.disturbance_true;
        tick.timing.compute_ns = compute_ns;
        records.push(tick);
        if k % PROGRESS_EVERY == 0 {
            progress(t_s);
        }
        if plant.diverged() {
            return Err(failed(format!("the plant diverged at t = {t_s:.3} s")));
        }
    }
    progress(scenario.duration_s);
    Ok(Trace::new(config.kind.name(), records))
}

/// [`super::TraceSource`] running each controller in process with its run config.
pub struct Source<'a> {
    pub model: &'a ModelParams,
}

impl super::TraceSource for Source<'_> {
    fn run(
        &mut self,
        controller: &str,
        scenario: &Scenario,
        progress: &dyn Fn(f64),
    ) -> Result<Trace, RunError> {
        let kind = crate::configs::kind_of(controller).ok_or_else(|| RunError::Failed {
            controller: controller.into(),
            reason: "unknown controller".into(),
        })?;
        let config = crate::configs::for_run(kind, self.model, scenario)?;
        run(self.model, scenario, &config, progress)
    }
}
