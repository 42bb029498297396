//! The training set of `auvms tune`: each training scenario with the config `auvms run` gives
//! it (whose b0 and sample period every evaluation keeps), and the cost of a set of gains over
//! all of them.

use auvms_config::ConfigError;
use auvms_control::config::{ControllerConfig, ControllerKind};
use auvms_eval::cost::{tuning_cost, DIVERGED};
use auvms_scenario::Scenario;
use plant_sim::ModelParams;
use rayon::prelude::*;

use crate::{configs, inprocess};

/// The scenarios a law is tuned on, with the model they run on.
pub struct Training {
    model: ModelParams,
    tasks: Vec<(Scenario, ControllerConfig)>,
}

impl Training {
    /// `scenarios` on `model`, each with the run config of the default law (its b0 and sample
    /// period are the scenario's, whatever law is tuned).
    pub fn new(model: ModelParams, scenarios: Vec<Scenario>) -> Result<Self, ConfigError> {
        let mut tasks = Vec::with_capacity(scenarios.len());
        for scenario in scenarios {
            let run_config = configs::for_run(ControllerKind::default(), &model, &scenario)?;
            tasks.push((scenario, run_config));
        }
        Ok(Self { model, tasks })
    }

    /// The mean over the training scenarios of the tuning cost of `gains` (its gains; b0 and
    /// the sample period are each scenario's). The scenarios run in parallel; the mean is
    /// summed in scenario order, so the cost is the same on any number of threads.
    pub fn cost(&self, gains: &ControllerConfig) -> f64 {
        let costs: Vec<f64> = self
            .tasks
            .par_iter()
            .map(|(scenario, run_config)| {
                let mut config = gains.clone();
                config.b0 = run_config.b0;
                config.sample_period_s = run_config.sample_period_s;
                match inprocess::run(&self.model, scenario, &config) {
                    Ok(trace) => {
                        tuning_cost(&trace, &scenario.actuator_limits, scenario.duration_s)
                    }
                    Err(_) => DIVERGED,
                }
            })
            .collect();
        costs.iter().sum::<f64>() / costs.len().max(1) as f64
    }
}
