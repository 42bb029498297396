//! In-process runs (`auvms_inprocess`: the plant and the daemon's own tick in this thread, no
//! IPC, the same order of operations as lockstep over IPC); their record is already the
//! daemon's telemetry, so it is the [`Trace`] as it stands. Used by
//! `auvms run --mode inprocess`, `auvms tune` and `auvms sweep`.

use auvms_control::config::ControllerConfig;
use auvms_scenario::Scenario;
use plant_sim::ModelParams;

use super::RunError;
use crate::trace::Trace;

/// One in-process run of `config` on `scenario`.
pub fn run(
    model: &ModelParams,
    scenario: &Scenario,
    config: &ControllerConfig,
) -> Result<Trace, RunError> {
    let started = std::time::Instant::now();
    let ticks = auvms_inprocess::run(model, scenario, config).map_err(|e| RunError::Failed {
        controller: config.kind.name().into(),
        reason: e.to_string(),
    })?;
    let mut trace = Trace::new(config.kind.name(), ticks);
    trace.sim_wall_s = started.elapsed().as_secs_f64();
    Ok(trace)
}

/// [`super::TraceSource`] running each controller in process with its run config.
pub struct Source<'a> {
    pub model: &'a ModelParams,
}

impl super::TraceSource for Source<'_> {
    fn run(
        &mut self,
        entry: &crate::selection::RunEntry,
        scenario: &Scenario,
        progress: &dyn Fn(f64),
    ) -> Result<Trace, RunError> {
        let config = crate::configs::for_entry(entry, self.model, scenario)?;
        let mut trace = run(self.model, scenario, &config)?;
        trace.controller = entry.label();
        progress(scenario.duration_s);
        Ok(trace)
    }
}
