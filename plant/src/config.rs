//! The `auvms-plant serve` config file: model, scenario, seed, pacing, thresholds.
//!
//! The defaults are the embedded `auvms-plant.toml`; a config file names only the keys it
//! changes. Unknown keys are refused; errors name the file, the key and what is allowed.

use auvms_config::ConfigFile;
use std::path::{Path, PathBuf};

use auvms_config::{check_range, ConfigError};
use auvms_scenario::Scenario;
use ipc_types::ServiceNames;
use serde::{Deserialize, Serialize};

use auvms_runtime::rt_setup::RtConfig;
use auvms_runtime::LoopMode;

/// Which [`Plant`](crate::plant::Plant) the process serves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlantKind {
    /// The coupled 9-DOF model (`plant-sim`); needs the `simulator` feature.
    #[default]
    Simulator,
    /// Nine decoupled double integrators ([`crate::loopback`]), to stage a controller on.
    Loopback,
}

impl PlantKind {
    pub fn name(self) -> &'static str {
        match self {
            Self::Simulator => "simulator",
            Self::Loopback => "loopback",
        }
    }
}

impl std::fmt::Display for PlantKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for PlantKind {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "simulator" => Ok(Self::Simulator),
            "loopback" => Ok(Self::Loopback),
            other => Err(format!(
                "unknown plant {other:?} (allowed: simulator, loopback)"
            )),
        }
    }
}

/// The embedded default config, as shipped.
pub const DEFAULT_CONFIG_TOML: &str = include_str!("../auvms-plant.toml");

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantConfig {
    /// What is served: the simulator or the loopback stub.
    pub plant: PlantKind,
    pub mode: LoopMode,
    pub service_prefix: String,
    /// Model file (the simulator's); the embedded default model when absent.
    pub model: Option<PathBuf>,
    /// `task1`, `task2`, `task1_sensors`, `task2_sensors` or a scenario file.
    pub scenario: String,
    /// Overrides the scenario's seed.
    pub seed: Option<u64>,
    /// Overrides the scenario's duration, s; payload events that would begin after it are
    /// dropped.
    pub duration_s: Option<f64>,
    /// 0: a fresh id per start.
    pub run_id: u64,
    /// realtime: how long the last command is held when no fresh one comes, ms (docs/faults.md
    /// says why 100).
    pub hold_last_ms: f64,
    /// realtime: after `hold_last_ms`, the held command ramps to zero over this long, ms.
    pub safe_ramp_ms: f64,
    pub lockstep_wait_ms: u64,
    pub start_delay_ms: u64,
    /// How the loop waits for commands: bounded spins before the event wait.
    pub wait: WaitConfig,
    pub rt: RtConfig,
}

/// How the plant waits for the command answering its state before it blocks on the command
/// event (an inter-processor wake-up, tens of us on a VM): polling for a bounded time first
/// takes the command within about a microsecond of its publish, at the CPU cost of the spin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WaitConfig {
    /// realtime: right after publishing a state, poll for its command for at most this long,
    /// us, then sleep to the next tick as usual; 0 never spins. A controller that spins for
    /// the state answers within a few us, which is what the spin costs per tick. Default 0;
    /// allowed [0, 250] us (a quarter of a 1 ms period).
    pub command_spin_us: u64,
    /// lockstep: poll (yielding the CPU between polls) for at most this long before blocking
    /// on the event, us; 0 never spins. Default 2000; allowed [0, 100000].
    pub lockstep_spin_us: u64,
}

impl Default for WaitConfig {
    fn default() -> Self {
        Self {
            command_spin_us: 0,
            lockstep_spin_us: 2000,
        }
    }
}

impl Default for PlantConfig {
    fn default() -> Self {
        Self {
            plant: PlantKind::Simulator,
            mode: LoopMode::Realtime,
            service_prefix: ipc_types::service::DEFAULT_PREFIX.to_owned(),
            model: None,
            scenario: "task1".to_owned(),
            seed: None,
            duration_s: None,
            run_id: 0,
            hold_last_ms: 100.0,
            safe_ramp_ms: 100.0,
            lockstep_wait_ms: 2000,
            start_delay_ms: 10,
            wait: WaitConfig::default(),
            rt: RtConfig::default(),
        }
    }
}

impl PlantConfig {
    pub fn embedded() -> Result<Self, ConfigError> {
        Self::from_toml_str(
            DEFAULT_CONFIG_TOML,
            Path::new("<embedded auvms-plant.toml>"),
        )
    }

    /// The scenario with this config's overrides applied.
    pub fn scenario(&self) -> Result<Scenario, ConfigError> {
        Ok(self.served_scenario()?.0)
    }

    /// The scenario with this config's overrides applied, and the digest of the scenario as
    /// read (before the overrides, which are this plant's and not the mission's), which the
    /// plant announces.
    pub fn served_scenario(&self) -> Result<(Scenario, u64), ConfigError> {
        let mut scenario = auvms_scenario::load_scenario(&self.scenario)?;
        let digest = scenario.digest()?;
        if let Some(seed) = self.seed {
            scenario.seed = seed;
        }
        if let Some(duration) = self.duration_s {
            // A shortened run keeps the payload events that begin within it.
            scenario.duration_s = duration;
            scenario.payload.retain(|p| p.attach_s <= duration);
        }
        scenario
            .validate()
            .map_err(|e| e.in_file(Path::new(&self.scenario)))?;
        Ok((scenario, digest))
    }

    /// The RT set-up the loop applies: `rt`, except that a lockstep loop that spins
    /// (`wait.lockstep_spin_us` > 0) keeps the normal scheduler: lockstep has no deadline for
    /// SCHED_FIFO to keep, and a spinning SCHED_FIFO thread would starve the normal-priority
    /// threads of its core; the normal scheduler preempts a spinner for them.
    pub fn rt_for_mode(&self) -> RtConfig {
        let mut rt = self.rt.clone();
        if self.mode == LoopMode::Lockstep && self.wait.lockstep_spin_us > 0 {
            rt.fifo_priority = 0;
        }
        rt
    }

    /// The model parameters.
    #[cfg(feature = "simulator")]
    pub fn model(&self) -> Result<plant_sim::ModelParams, ConfigError> {
        match &self.model {
            Some(path) => plant_sim::load_model(path),
            None => Ok(plant_sim::default_model()),
        }
    }

    /// The model parameters and their digest, which the plant announces.
    #[cfg(feature = "simulator")]
    pub fn model_with_digest(&self) -> Result<(plant_sim::ModelParams, u64), ConfigError> {
        let model = self.model()?;
        let path = self
            .model
            .clone()
            .unwrap_or_else(|| "<embedded model>".into());
        let digest = auvms_config::digest(&model, &path)?;
        Ok((model, digest))
    }
}

impl ConfigFile for PlantConfig {
    fn validate(&self) -> Result<(), ConfigError> {
        ServiceNames::new(&self.service_prefix).map_err(|e| {
            ConfigError::invalid("service_prefix", &self.service_prefix, e.to_string())
        })?;
        if let Some(duration) = self.duration_s {
            check_range("duration_s", duration, 1e-3, 86_400.0)?;
        }
        // Below two periods even a command answering the last state would not be held.
        check_range("hold_last_ms", self.hold_last_ms, 2.0, 10_000.0)?;
        check_range("safe_ramp_ms", self.safe_ramp_ms, 0.0, 10_000.0)?;
        check_range(
            "lockstep_wait_ms",
            self.lockstep_wait_ms as f64,
            1.0,
            600_000.0,
        )?;
        check_range("start_delay_ms", self.start_delay_ms as f64, 0.0, 60_000.0)?;
        // The plant's period is the scenario's (1 ms for the shipped ones); a spin is a
        // fraction of it, so that a SCHED_FIFO plant is never near the kernel's RT throttling.
        check_range(
            "wait.command_spin_us",
            self.wait.command_spin_us as f64,
            0.0,
            250.0,
        )?;
        check_range(
            "wait.lockstep_spin_us",
            self.wait.lockstep_spin_us as f64,
            0.0,
            100_000.0,
        )?;
        self.rt.validate("rt")?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_config_file_says_what_the_defaults_are() {
        assert_eq!(PlantConfig::embedded().unwrap(), PlantConfig::default());
    }

    #[test]
    fn a_printed_config_reads_back_unchanged() {
        let config = PlantConfig {
            seed: Some(7),
            duration_s: Some(5.0),
            ..PlantConfig::default()
        };
        let back = PlantConfig::from_toml_str(&config.to_toml(), Path::new("printed")).unwrap();
        assert_eq!(back, config);
    }

    #[test]
    fn a_negative_hold_is_refused_with_its_key() {
        let error = PlantConfig::from_toml_str("hold_last_ms = -1.0\n", Path::new("p.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("p.toml") && error.contains("hold_last_ms"),
            "{error}"
        );
    }

    #[test]
    fn a_command_spin_beyond_a_quarter_period_is_refused_with_its_key() {
        let error =
            PlantConfig::from_toml_str("[wait]\ncommand_spin_us = 400\n", Path::new("p.toml"))
                .unwrap_err()
                .to_string();
        assert!(error.contains("wait.command_spin_us"), "{error}");
        assert!(
            PlantConfig::from_toml_str("[wait]\ncommand_spin_us = 50\n", Path::new("p.toml"))
                .is_ok()
        );
    }

    #[test]
    fn the_duration_override_shortens_the_scenario() {
        let config = PlantConfig {
            duration_s: Some(5.0),
            ..PlantConfig::default()
        };
        assert_eq!(config.scenario().unwrap().duration_s, 5.0);
    }
}
