//! The controller config each run uses: the shipped defaults, the gains found by `auvms tune`
//! (`daemon/src/control/tuned.toml`), and b0 computed from the plant model at the scenario's
//! initial configuration (DESIGN.md section 3).

use std::path::Path;

use auvms_daemon::control::config::{ControllerConfig, ControllerKind};
use ipc_types::scenario::Scenario;
use ipc_types::{ConfigError, ModelParams};

/// The tuned-gains file, embedded.
pub const TUNED_TOML: &str = include_str!("../../daemon/src/control/tuned.toml");
/// Its path in the source tree, for `auvms tune --write` and error messages.
pub const TUNED_PATH: &str = "daemon/src/control/tuned.toml";

/// The controller kind called `name`.
pub fn kind_of(name: &str) -> Option<ControllerKind> {
    ControllerKind::ALL.into_iter().find(|k| k.name() == name)
}

/// The tuned gains, as a config whose sections are the tuned ones (defaults elsewhere).
pub fn tuned() -> Result<ControllerConfig, ConfigError> {
    ControllerConfig::from_toml_str(TUNED_TOML, Path::new(TUNED_PATH))
}

/// The config for running `kind` on `scenario` with `model`'s b0.
pub fn for_run(
    kind: ControllerKind,
    model: &ModelParams,
    scenario: &Scenario,
) -> Result<ControllerConfig, ConfigError> {
    let tuned = tuned()?;
    let mut config = ControllerConfig::default_for(kind);
    config.pid = tuned.pid;
    config.cflc = tuned.cflc;
    config.smadrc = tuned.smadrc;
    config.ladrc = tuned.ladrc;
    config.b0 = plant_sim::nominal_b0(model, &scenario.initial.q);
    config.sample_period_s = model.integrator.period_s;
    Ok(config)
}
