//! The plant a run comes from must be the one this controller is set up for: the same
//! scenario, mode and period. The plant announces what it serves in every state
//! ([`PlantAnnouncement`], the mode in [`StateFlags::LOCKSTEP`]); the loop compares a run's
//! first state with [`ExpectedPlant`] before it answers, and refuses the run otherwise (the
//! daemon exits with status 2, naming both sides' values). A controller tracking another
//! scenario's reference, or pacing itself to another period, would drive the vehicle with
//! no warning on either side.

use auvms_config::ConfigError;
use auvms_runtime::LoopMode;
use ipc_types::control::fixed_text;
use ipc_types::{PlantAnnouncement, PlantState, StateFlags};

use crate::config::{DaemonConfig, ReferenceSource};

/// What this controller expects a plant to announce.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ExpectedPlant {
    /// The controller's own scenario (name, digest) and period, in the plant's terms.
    pub own: PlantAnnouncement,
    pub mode: LoopMode,
    pub reference_source: ReferenceSource,
}

/// Why a plant is not the one this controller is set up for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum PeerMismatch {
    #[error(
        "the plant serves scenario {:?} (digest {:#018x}), this controller's scenario is {:?} \
         (digest {:#018x}): start both on the same scenario (--scenario)",
        .plant.scenario_name(), .plant.scenario_digest, .own.scenario_name(), .own.scenario_digest
    )]
    Scenario {
        plant: PlantAnnouncement,
        own: PlantAnnouncement,
    },
    #[error(
        "the plant announces no scenario (a hardware plant) and this controller's \
         reference_source is shared_scenario: to track this controller's own scenario {:?}, \
         set reference_source = \"own_scenario\" (--reference-source own_scenario)",
        .own.scenario_name()
    )]
    NoScenario { own: PlantAnnouncement },
    #[error(
        "the plant runs in {plant} mode, this controller in {own} mode: start both with the \
         same --mode"
    )]
    Mode { plant: LoopMode, own: LoopMode },
    #[error(
        "the plant runs at a period of {plant_ns} ns, this controller at {own_ns} ns \
         (rate_hz): the plant's model period_s and the controller's rate_hz must agree"
    )]
    Period { plant_ns: u64, own_ns: u64 },
}

impl ExpectedPlant {
    /// What `config`, running `scenario`, expects.
    pub fn of(
        config: &DaemonConfig,
        scenario: &auvms_scenario::Scenario,
    ) -> Result<Self, ConfigError> {
        Ok(Self {
            own: PlantAnnouncement {
                scenario_digest: scenario.digest()?,
                model_digest: PlantAnnouncement::NO_MODEL,
                period_ns: config.period_ns(),
                scenario_name: fixed_text(&scenario.name),
            },
            mode: config.mode,
            reference_source: config.reference_source,
        })
    }

    /// Whether `state`, the first of a run, comes from a plant this controller may serve.
    pub fn check(&self, state: &PlantState) -> Result<(), PeerMismatch> {
        let plant = state.announced;
        let plant_mode = if StateFlags(state.flags).contains(StateFlags::LOCKSTEP) {
            LoopMode::Lockstep
        } else {
            LoopMode::Realtime
        };
        if plant_mode != self.mode {
            return Err(PeerMismatch::Mode {
                plant: plant_mode,
                own: self.mode,
            });
        }
        if plant.period_ns != self.own.period_ns {
            return Err(PeerMismatch::Period {
                plant_ns: plant.period_ns,
                own_ns: self.own.period_ns,
            });
        }
        match (plant.has_scenario(), self.reference_source) {
            (false, ReferenceSource::OwnScenario | ReferenceSource::External) => Ok(()),
            (false, ReferenceSource::SharedScenario) => {
                Err(PeerMismatch::NoScenario { own: self.own })
            }
            (true, _) if plant.scenario_digest == self.own.scenario_digest => Ok(()),
            (true, _) => Err(PeerMismatch::Scenario {
                plant,
                own: self.own,
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn expected(source: ReferenceSource) -> ExpectedPlant {
        let config = DaemonConfig {
            reference_source: source,
            ..DaemonConfig::default()
        };
        let scenario = auvms_scenario::load_scenario(&config.scenario).unwrap();
        ExpectedPlant::of(&config, &scenario).unwrap()
    }

    fn state_of(announced: PlantAnnouncement) -> PlantState {
        PlantState {
            announced,
            ..PlantState::at_rest(1, 0, announced.period_ns, 0)
        }
    }

    #[test]
    fn the_same_scenario_mode_and_period_is_served() {
        let expected = expected(ReferenceSource::SharedScenario);
        assert_eq!(expected.check(&state_of(expected.own)), Ok(()));
    }

    #[test]
    fn another_scenario_is_refused_with_both_names() {
        let expected = expected(ReferenceSource::OwnScenario);
        let task2 = auvms_scenario::load_scenario("task2").unwrap();
        let plant = PlantAnnouncement {
            scenario_digest: task2.digest().unwrap(),
            scenario_name: fixed_text("task2"),
            ..expected.own
        };
        let error = expected.check(&state_of(plant)).unwrap_err().to_string();
        assert!(
            error.contains("\"task2\"") && error.contains("\"task1\""),
            "{error}"
        );
    }

    #[test]
    fn no_scenario_is_served_only_with_an_own_reference() {
        let plant = PlantAnnouncement {
            scenario_digest: PlantAnnouncement::NO_SCENARIO,
            scenario_name: [0; ipc_types::SCENARIO_NAME_LEN],
            ..expected(ReferenceSource::OwnScenario).own
        };
        assert_eq!(
            expected(ReferenceSource::OwnScenario).check(&state_of(plant)),
            Ok(())
        );
        assert_eq!(
            expected(ReferenceSource::External).check(&state_of(plant)),
            Ok(())
        );
        assert!(matches!(
            expected(ReferenceSource::SharedScenario).check(&state_of(plant)),
            Err(PeerMismatch::NoScenario { .. })
        ));
    }

    #[test]
    fn another_mode_or_period_is_refused() {
        let expected = expected(ReferenceSource::SharedScenario);
        let mut lockstep = state_of(expected.own);
        lockstep.flags |= StateFlags::LOCKSTEP;
        assert_eq!(
            expected.check(&lockstep),
            Err(PeerMismatch::Mode {
                plant: LoopMode::Lockstep,
                own: LoopMode::Realtime
            })
        );
        let slow = PlantAnnouncement {
            period_ns: 2_000_000,
            ..expected.own
        };
        assert_eq!(
            expected.check(&state_of(slow)),
            Err(PeerMismatch::Period {
                plant_ns: 2_000_000,
                own_ns: 1_000_000
            })
        );
    }
}
