//! The controller config each run uses: the shipped defaults (which carry the gains found by
//! `auvms tune`, `daemon/src/control/tuned.toml`), and b0 computed from the plant model at the
//! scenario's initial configuration (DESIGN.md section 3, docs/model.md).

use auvms_daemon::control::config::{ControllerConfig, ControllerKind};
use ipc_types::scenario::Scenario;
use ipc_types::{ConfigError, ModelParams};

/// The tuned-gains file's path in the source tree, for `auvms tune --write` and error messages.
pub const TUNED_PATH: &str = "daemon/src/control/tuned.toml";

/// The controller kind called `name`.
pub fn kind_of(name: &str) -> Option<ControllerKind> {
    ControllerKind::ALL.into_iter().find(|k| k.name() == name)
}

/// The config for running `kind` on `scenario` with `model`'s b0.
pub fn for_run(
    kind: ControllerKind,
    model: &ModelParams,
    scenario: &Scenario,
) -> Result<ControllerConfig, ConfigError> {
    let mut config = ControllerConfig::default_for(kind);
    config.b0 = plant_sim::nominal_b0(model, &scenario.initial.q);
    config.sample_period_s = model.integrator.period_s;
    Ok(config)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_gains_are_the_tuned_ones_not_the_starting_points() {
        use auvms_daemon::control::config::{CflcGains, PidGains};
        let shipped = ControllerConfig::default_for(ControllerKind::Pid);
        assert_ne!(shipped.pid, PidGains::default());
        assert_ne!(shipped.cflc, CflcGains::default());
    }

    #[test]
    fn a_run_config_takes_b0_from_the_model_at_the_initial_configuration() {
        let model = plant_sim::default_model();
        let scenario = ipc_types::scenario::load_scenario("task1").unwrap();
        let config = for_run(ControllerKind::Fsmadrc, &model, &scenario).unwrap();
        assert_eq!(
            config.b0,
            plant_sim::nominal_b0(&model, &scenario.initial.q)
        );
        assert_eq!(config.kind, ControllerKind::Fsmadrc);
    }
}
