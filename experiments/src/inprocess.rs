//! In-process runs as traces (`auvms_inprocess`: the plant and the daemon's own tick in this
//! thread, no IPC, the same order of operations as lockstep over IPC); their record is already
//! the daemon's telemetry, so it is the [`Trace`] as it stands. The runs behind
//! `auvms run --mode inprocess`, `auvms tune`, `auvms sweep` and the bench's speed step.

use auvms_control::config::{ControllerConfig, ControllerKind};
use auvms_eval::trace::{Trace, TunerResting};
use auvms_scenario::Scenario;
use plant_sim::ModelParams;

/// An in-process run that could not be made (the controller or the plant refused to start).
#[derive(Debug, thiserror::Error)]
#[error("{controller} run: {reason}")]
pub struct RunFailed {
    pub controller: String,
    pub reason: String,
}

/// One in-process run of `config` on `scenario`.
pub fn run(
    model: &ModelParams,
    scenario: &Scenario,
    config: &ControllerConfig,
) -> Result<Trace, RunFailed> {
    let started = std::time::Instant::now();
    let ticks = auvms_inprocess::run(model, scenario, config).map_err(|e| RunFailed {
        controller: config.kind.name().into(),
        reason: e.to_string(),
    })?;
    let mut trace = Trace::new(config.kind.name(), ticks);
    trace.sim_wall_s = started.elapsed().as_secs_f64();
    trace.tuner_resting = tuner_resting(scenario, config)?;
    Ok(trace)
}

/// What FSMADRC's telemetry sits at while its tuner rests, for [`Trace::tuner_resting`];
/// `None` for the other laws.
pub fn tuner_resting(
    scenario: &Scenario,
    config: &ControllerConfig,
) -> Result<Option<TunerResting>, RunFailed> {
    if config.kind != ControllerKind::Fsmadrc {
        return Ok(None);
    }
    let resting = auvms_inprocess::tuner_resting(config, scenario).map_err(|e| RunFailed {
        controller: config.kind.name().into(),
        reason: e.to_string(),
    })?;
    Ok(resting.map(|(k, w_o)| TunerResting { k, w_o }))
}
