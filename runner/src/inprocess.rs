//! [`TraceSource`](super::TraceSource) running each controller in process
//! ([`auvms_experiments::inprocess`]) with its run config.

use auvms_control::config::LawGains;
use auvms_eval::selection::RunEntry;
use auvms_eval::trace::Trace;
use auvms_experiments::{configs, inprocess};
use auvms_scenario::Scenario;
use plant_sim::ModelParams;

use super::RunError;

/// Each controller in this process, on `model`.
pub struct Source<'a> {
    pub model: &'a ModelParams,
    /// Every law's gains, when not the built-in ones ([`configs::for_entry`]).
    pub gains: Option<&'a LawGains>,
}

impl super::TraceSource for Source<'_> {
    fn run(
        &mut self,
        entry: &RunEntry,
        scenario: &Scenario,
        progress: &dyn Fn(f64),
    ) -> Result<Trace, RunError> {
        let config = configs::for_entry(entry, self.model, scenario, self.gains)?;
        let mut trace = inprocess::run(self.model, scenario, &config)?;
        trace.controller = entry.label();
        progress(scenario.duration_s);
        Ok(trace)
    }
}
