//! In-process runs (`auvms_inprocess`: the plant and one controller in this thread, no
//! IPC, the same order of operations as lockstep over IPC), recorded as a [`Trace`]. Used by
//! `auvms run --mode inprocess`, `auvms tune` and `auvms sweep`.

use auvms_control::config::ControllerConfig;
use auvms_inprocess::{RunRecord, IN_PROCESS_RUN_ID};
use auvms_scenario::Scenario;
use ipc_types::Telemetry;
use plant_sim::ModelParams;

use super::RunError;
use crate::trace::{blank_telemetry, Trace};

/// The run's ticks as telemetry records, so every output reads one type.
fn to_trace(name: &str, record: RunRecord) -> Trace {
    let ticks: Vec<Telemetry> = record
        .ticks
        .iter()
        .enumerate()
        .map(|(k, r)| {
            let mut tick = blank_telemetry();
            tick.header.run_id = IN_PROCESS_RUN_ID;
            tick.header.seq = k as u64;
            tick.state_seq = k as u64;
            tick.sim_time_ns = (r.time_s * 1e9).round() as u64;
            tick.reference_pos = r.reference.pos;
            tick.reference_vel = r.reference.vel;
            tick.reference_acc = r.reference.acc;
            tick.q = r.q;
            tick.qd = r.qd;
            tick.u = r.u;
            let d = &r.diagnostics;
            (tick.z1, tick.z2, tick.z3, tick.k, tick.w_o) = (d.z1, d.z2, d.z3, d.k, d.w_o);
            tick.disturbance_true = r.disturbance_true;
            tick
        })
        .collect();
    let mut trace = Trace::new(name, ticks);
    trace.compute_ns = Some(record.compute_ns);
    trace
}

/// One in-process run of `config` on `scenario`.
pub fn run(
    model: &ModelParams,
    scenario: &Scenario,
    config: &ControllerConfig,
) -> Result<Trace, RunError> {
    let record = auvms_inprocess::run(model, scenario, config).map_err(|e| RunError::Failed {
        controller: config.kind.name().into(),
        reason: e.to_string(),
    })?;
    Ok(to_trace(config.kind.name(), record))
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
        let kind = super::controller_kind(controller)?;
        let config = crate::configs::for_run(kind, self.model, scenario)?;
        let trace = run(self.model, scenario, &config)?;
        progress(scenario.duration_s);
        Ok(trace)
    }
}
