//! The controller config each run uses: the shipped defaults (which carry the gains found by
//! `auvms tune`, `control/src/tuned.toml`), and b0 computed from the plant model over
//! the configurations the scenario asks for ([`b0_for_task`], docs/model.md).

use auvms_config::ConfigError;
use auvms_control::config::{ControllerConfig, ControllerKind};
use auvms_control::reference::Reference;
use auvms_scenario::Scenario;
use ipc_types::CHANNELS;
use plant_sim::ModelParams;

/// The tuned-gains file's path in the source tree, for `auvms tune --write` and error messages.
pub const TUNED_PATH: &str = "control/src/tuned.toml";

/// The controller kind called `name`.
pub fn kind_of(name: &str) -> Option<ControllerKind> {
    ControllerKind::ALL.into_iter().find(|k| k.name() == name)
}

/// How often the reference is sampled when looking for the task's largest input gains, s.
const B0_SCAN_STEP_S: f64 = 0.01;

/// b0 for a task: per channel the largest `(M(q)^-1)_ii` over the configurations it asks for,
/// the initial one and the reference every 10 ms.
///
/// An ADRC loop stays stable while the true input gain is below about twice b0, and only slows
/// when it is smaller. The arm's pose moves joint 1's gain ninefold in Task II: 2.6 with the
/// arm stretched at the start, 23.5 folded at t = 4.3 s. With b0 taken at the start that ratio
/// reached 9 there and every ADRC law chattered at the torque limits (FSMADRC lost the joint);
/// with the largest gain the ratio stays at most 1 on every channel.
pub fn b0_for_task(model: &ModelParams, scenario: &Scenario) -> [f64; CHANNELS] {
    let reference = Reference::new(scenario.reference.clone());
    let samples = (scenario.duration_s / B0_SCAN_STEP_S).ceil() as usize;
    let along = (0..=samples).map(|k| reference.sample(k as f64 * B0_SCAN_STEP_S).pos);
    plant_sim::largest_b0(model, std::iter::once(scenario.initial.q).chain(along))
}

/// The config for running `kind` on `scenario` with `model`'s b0 for it.
pub fn for_run(
    kind: ControllerKind,
    model: &ModelParams,
    scenario: &Scenario,
) -> Result<ControllerConfig, ConfigError> {
    let mut config = ControllerConfig::default_for(kind);
    config.b0 = b0_for_task(model, scenario);
    config.sample_period_s = model.integrator.period_s;
    Ok(config)
}

/// The config of one run of a comparison: [`for_run`] with the entry's gain set.
pub fn for_entry(
    entry: &crate::selection::RunEntry,
    model: &ModelParams,
    scenario: &Scenario,
) -> Result<ControllerConfig, ConfigError> {
    let kind = kind_of(entry.law).ok_or_else(|| {
        ConfigError::invalid(
            "controller",
            entry.law,
            "allowed: fsmadrc, smadrc, ladrc, pid, cflc",
        )
    })?;
    let config = for_run(kind, model, scenario)?;
    Ok(match entry.gains {
        crate::selection::GainSet::Paper => config.with_paper_gains(),
        crate::selection::GainSet::Tuned => config,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_gains_are_the_tuned_ones_not_the_starting_points() {
        use auvms_control::config::{CflcGains, PidGains};
        let shipped = ControllerConfig::default_for(ControllerKind::Pid);
        assert_ne!(shipped.pid, PidGains::default());
        assert_ne!(shipped.cflc, CflcGains::default());
    }

    #[test]
    fn a_run_config_takes_the_largest_input_gains_of_the_task() {
        let model = plant_sim::default_model();
        let scenario = auvms_scenario::load_scenario("task2").unwrap();
        let config = for_run(ControllerKind::Fsmadrc, &model, &scenario).unwrap();
        assert_eq!(config.b0, b0_for_task(&model, &scenario));
        assert_eq!(config.kind, ControllerKind::Fsmadrc);
        // Never below the gains at the start, and for joint 1 in Task II far above them: the
        // arm folds, joint 1's inertia drops.
        let at_start = plant_sim::nominal_b0(&model, &scenario.initial.q);
        for (i, (task, start)) in config.b0.iter().zip(&at_start).enumerate() {
            assert!(task >= start, "channel {i}");
        }
        assert!(
            config.b0[6] > 5.0 * at_start[6],
            "joint 1: {} vs {}",
            config.b0[6],
            at_start[6]
        );
    }
}
