//! The controller daemon's config file (`--config`, `--print-config`) and its gains file
//! (`--gains-file`, `gains_file`).
//!
//! The defaults are the embedded `auvms-controller.toml`; a config file names only the keys it
//! changes. The laws' gains come from a gains file (`gains/tuned.toml`, built in, unless one
//! is named), with the config's `[controller.*]` keys on top. Unknown keys are refused, and
//! every error names the file, the key and what is allowed.

use auvms_config::ConfigFile;
use std::path::{Path, PathBuf};

use auvms_config::{check_range, ConfigError};
use auvms_runtime::rt_setup::RtConfig;
use auvms_runtime::LoopMode;
use ipc_types::ServiceNames;
use serde::{Deserialize, Serialize};

use crate::rt::boundary::StateBounds;
use crate::rt::external::ExternalReferenceConfig;
use crate::rt::failsafe::{FailSafeSettings, SafeCommand};
use auvms_control::config::{
    ControllerConfig, LawGains, BUILTIN_GAINS_NAME, PAPER_GAINS, TUNED_GAINS,
};

/// The embedded default config, as shipped.
pub const DEFAULT_CONFIG_TOML: &str = include_str!("../auvms-controller.toml");
/// The name under which errors in [`DEFAULT_CONFIG_TOML`] are reported.
const EMBEDDED_CONFIG_NAME: &str = "<embedded auvms-controller.toml>";

/// Everything `auvms-controller` reads.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DaemonConfig {
    pub mode: LoopMode,
    pub service_prefix: String,
    /// A built-in scenario (`task1`, `task2`, `task1_sensors`, `task2_sensors`, `family`,
    /// `holdout`) or a scenario file.
    pub scenario: String,
    /// Whether the plant must announce this same scenario (`shared_scenario`), or the
    /// controller tracks its own scenario for a plant that announces none (`own_scenario`),
    /// or a reference published from outside (`external`, bounded by `[external_reference]`).
    pub reference_source: ReferenceSource,
    pub rate_hz: f64,
    pub output_dir: PathBuf,
    /// The gains file the laws' gains come from (the form of `gains/tuned.toml`), beneath the
    /// `[controller.*]` keys of this config: `tuned` or `paper` for a built-in set, else a
    /// path (a relative one is read from the working directory). Left out: the built-in
    /// `tuned` set.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gains_file: Option<PathBuf>,
    pub timing: TimingConfig,
    pub thresholds: Thresholds,
    /// What the controller does while no fresh state comes: DEGRADED, then SAFE.
    pub failsafe: FailSafeConfig,
    /// How the loop waits for a state: bounded spins before the event wait.
    pub wait: WaitConfig,
    /// A state beyond these is refused as corrupt.
    pub state_bounds: StateBounds,
    /// With `reference_source = "external"`: the reference's bounds, rates and staleness.
    pub external_reference: ExternalReferenceConfig,
    pub rt: RtConfig,
    pub controller: ControllerConfig,
}

/// Where the reference the controller tracks comes from, and so what it asks of the plant's
/// announcement (`crate::rt::peer`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum ReferenceSource {
    /// The controller's `scenario`, which the plant must announce too (a simulated plant);
    /// a plant that announces another scenario, or none, is refused.
    #[default]
    #[value(name = "shared_scenario")]
    SharedScenario,
    /// The controller's own `scenario`, for a plant that announces none (hardware); a plant
    /// that announces another scenario is still refused.
    #[value(name = "own_scenario")]
    OwnScenario,
    /// A reference published on `{prefix}/controller/reference` (`auvms-ros2 --references`),
    /// checked against `[external_reference]` and approached at its rates; before the first
    /// one, and when they stop, the controller holds. The scenario still gives the actuator
    /// limits, the sensors and the payload; a plant that announces none is served, one that
    /// announces another scenario is refused.
    #[value(name = "external")]
    External,
}

impl std::fmt::Display for ReferenceSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::SharedScenario => "shared_scenario",
            Self::OwnScenario => "own_scenario",
            Self::External => "external",
        })
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TimingConfig {
    /// Length of one `.hlog` interval, s.
    pub interval_s: f64,
}

/// When the loop gives up on the plant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Thresholds {
    pub stale_after_ticks: u32,
    pub phase_lead_us: u64,
    pub state_wait_us: u64,
    pub plant_silent_ms: u64,
}

/// The graded fail-safe after `thresholds.stale_after_ticks` stale ticks (docs/timing.md,
/// "Riding through stalls", says why these defaults).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FailSafeConfig {
    /// The longest the law runs on its observers' prediction (DEGRADED) before SAFE, ms; 0
    /// goes SAFE at once. Default 100; allowed [0, 5000].
    pub degraded_max_ms: u64,
    /// SAFE ramps from the last command to the safe command over this long, ms; 0 steps.
    /// Default 100; allowed [0, 5000].
    pub safe_ramp_ms: u64,
    /// What SAFE commands: `hold` (zero hull wrench, the arm's joints holding against the
    /// nominal model's weight and buoyancy) or `zero`. Default `hold`.
    pub safe_command: SafeCommand,
}

impl Default for FailSafeConfig {
    fn default() -> Self {
        Self {
            degraded_max_ms: 100,
            safe_ramp_ms: 100,
            safe_command: SafeCommand::Hold,
        }
    }
}

/// How the loop waits for a state before it blocks on the state event.
///
/// A blocked controller is woken by the plant's event, which costs an inter-processor wake-up
/// (tens of us on a VM); polling the state service for a bounded time first answers within
/// about a microsecond of the publish, at the CPU cost of the spin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WaitConfig {
    /// realtime: after waking, poll for the state for at most this long before blocking on
    /// the event, us; 0 never spins. The spin covers `phase_lead_us` plus the plant's own
    /// wake-up and step, so it costs about that much CPU per tick. Default 0; allowed
    /// [0, period / 4].
    pub state_spin_us: u64,
    /// lockstep: poll (yielding the CPU between polls) for at most this long before blocking
    /// on the event, us; 0 never spins. Default 2000; allowed [0, 100000].
    pub lockstep_spin_us: u64,
}

impl Default for WaitConfig {
    fn default() -> Self {
        Self {
            state_spin_us: 0,
            lockstep_spin_us: 2000,
        }
    }
}

impl Default for DaemonConfig {
    fn default() -> Self {
        Self {
            mode: LoopMode::Realtime,
            service_prefix: ipc_types::service::DEFAULT_PREFIX.to_owned(),
            scenario: "task1".to_owned(),
            reference_source: ReferenceSource::SharedScenario,
            rate_hz: 1000.0,
            output_dir: PathBuf::from("timing"),
            gains_file: None,
            timing: TimingConfig::default(),
            thresholds: Thresholds::default(),
            failsafe: FailSafeConfig::default(),
            wait: WaitConfig::default(),
            state_bounds: StateBounds::default(),
            external_reference: ExternalReferenceConfig::default(),
            rt: RtConfig::default(),
            controller: ControllerConfig::default(),
        }
    }
}

impl Default for TimingConfig {
    fn default() -> Self {
        Self { interval_s: 1.0 }
    }
}

impl Default for Thresholds {
    fn default() -> Self {
        Self {
            stale_after_ticks: 3,
            phase_lead_us: 100,
            state_wait_us: 500,
            plant_silent_ms: 1000,
        }
    }
}

impl DaemonConfig {
    /// The embedded default.
    pub fn embedded() -> Result<Self, ConfigError> {
        Self::from_toml_str(DEFAULT_CONFIG_TOML, Path::new(EMBEDDED_CONFIG_NAME))
    }

    /// Reads the config file at `path` (the embedded default when `None`) over the gains file
    /// `gains_file`, or else the config's own `gains_file`, or else the built-in gains: each
    /// law's gains are the gains file's with the keys of the config's `[controller.*]` tables
    /// on top. Errors name the file (config or gains) and the key.
    pub fn load_with_gains(
        path: Option<&Path>,
        gains_file: Option<&Path>,
    ) -> Result<Self, ConfigError> {
        let (text, label) = match path {
            Some(path) => (
                std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
                    path: path.to_owned(),
                    source,
                })?,
                path,
            ),
            None => (
                DEFAULT_CONFIG_TOML.to_owned(),
                Path::new(EMBEDDED_CONFIG_NAME),
            ),
        };
        let mut config: Self = auvms_config::parse_toml(&text, label)?;
        if let Some(gains_file) = gains_file {
            config.gains_file = Some(gains_file.to_owned());
        }
        if let Some(gains_file) = &config.gains_file {
            let gains = LawGains::named_or_load(gains_file)?;
            let table: toml::Table = auvms_config::parse_toml(&text, label)?;
            let given = table.get("controller").and_then(toml::Value::as_table);
            config.controller = config
                .controller
                .over_gains(&gains, given)
                .map_err(|e| e.in_file(label))?;
        }
        config.validate().map_err(|e| e.in_file(label))?;
        Ok(config)
    }

    /// Where the laws' gains come from, for logs and `--print-config`.
    pub fn gains_source(&self) -> String {
        match &self.gains_file {
            Some(path) if path.as_os_str() == PAPER_GAINS => {
                "paper (the built-in gains/paper.toml)".to_owned()
            }
            Some(path) if path.as_os_str() == TUNED_GAINS => {
                format!("tuned (the built-in {BUILTIN_GAINS_NAME})")
            }
            Some(path) => path.display().to_string(),
            None => format!("tuned (the built-in {BUILTIN_GAINS_NAME})"),
        }
    }

    /// The RT set-up the loop applies: `rt`, except that a lockstep loop that spins
    /// (`wait.lockstep_spin_us` > 0) keeps the normal scheduler. Lockstep has no deadline for
    /// SCHED_FIFO to keep, and a spinning SCHED_FIFO thread would starve the normal-priority
    /// threads of its core (a recorder draining the telemetry); the normal scheduler preempts
    /// a spinner for them.
    pub fn rt_for_mode(&self) -> RtConfig {
        let mut rt = self.rt.clone();
        if self.mode == LoopMode::Lockstep && self.wait.lockstep_spin_us > 0 {
            rt.fifo_priority = 0;
        }
        rt
    }

    /// The fail-safe's timing in ns.
    pub fn failsafe_settings(&self) -> FailSafeSettings {
        FailSafeSettings {
            stale_after_ticks: self.thresholds.stale_after_ticks,
            degraded_max_ns: self.failsafe.degraded_max_ms * 1_000_000,
            safe_ramp_ns: self.failsafe.safe_ramp_ms * 1_000_000,
        }
    }

    /// Loop period, ns.
    pub fn period_ns(&self) -> u64 {
        (1e9 / self.rate_hz).round() as u64
    }
}

/// The same error with its key inside table `table`.
fn prefixed(table: &str, error: ConfigError) -> ConfigError {
    match error {
        ConfigError::Invalid {
            path,
            key,
            value,
            allowed,
        } => ConfigError::Invalid {
            path,
            key: format!("{table}.{key}"),
            value,
            allowed,
        },
        other => other,
    }
}

impl ConfigFile for DaemonConfig {
    fn validate(&self) -> Result<(), ConfigError> {
        ServiceNames::new(&self.service_prefix).map_err(|e| {
            ConfigError::invalid("service_prefix", &self.service_prefix, e.to_string())
        })?;
        check_range("rate_hz", self.rate_hz, 10.0, 10_000.0)?;
        check_range("timing.interval_s", self.timing.interval_s, 0.01, 3600.0)?;
        let t = &self.thresholds;
        check_range(
            "thresholds.stale_after_ticks",
            f64::from(t.stale_after_ticks),
            1.0,
            1000.0,
        )?;
        check_range(
            "thresholds.phase_lead_us",
            t.phase_lead_us as f64,
            0.0,
            900.0,
        )?;
        check_range(
            "thresholds.state_wait_us",
            t.state_wait_us as f64,
            10.0,
            900.0,
        )?;
        check_range(
            "thresholds.plant_silent_ms",
            t.plant_silent_ms as f64,
            10.0,
            600_000.0,
        )?;
        let f = &self.failsafe;
        check_range(
            "failsafe.degraded_max_ms",
            f.degraded_max_ms as f64,
            0.0,
            5000.0,
        )?;
        check_range("failsafe.safe_ramp_ms", f.safe_ramp_ms as f64, 0.0, 5000.0)?;
        // A plant silent for plant_silent_ms ends the run: the fail-safe must be through by then.
        check_range(
            "failsafe.degraded_max_ms + failsafe.safe_ramp_ms",
            (f.degraded_max_ms + f.safe_ramp_ms) as f64,
            0.0,
            t.plant_silent_ms as f64,
        )?;
        // A spin is a fraction of the period: a SCHED_FIFO thread that spins most of a second
        // is throttled by the kernel.
        let period_us = 1e6 / self.rate_hz;
        check_range(
            "wait.state_spin_us",
            self.wait.state_spin_us as f64,
            0.0,
            (period_us / 4.0).floor(),
        )?;
        check_range(
            "wait.lockstep_spin_us",
            self.wait.lockstep_spin_us as f64,
            0.0,
            100_000.0,
        )?;
        self.state_bounds.validate("state_bounds")?;
        self.external_reference.validate("external_reference")?;
        self.rt.validate("rt")?;
        self.controller
            .validate()
            .map_err(|e| prefixed("controller", e))?;
        let period_s = 1.0 / self.rate_hz;
        if (self.controller.sample_period_s - period_s).abs() > 1e-12 {
            return Err(ConfigError::invalid(
                "controller.sample_period_s",
                self.controller.sample_period_s,
                format!("allowed: 1 / rate_hz = {period_s} s (the loop's period)"),
            ));
        }
        // A tick waits for its state until `state_wait_us` past the plant's tick; the next one
        // wakes `phase_lead_us` before the plant's next tick. Overlapping, every wait would
        // run into the next deadline.
        let window_us = (t.phase_lead_us + t.state_wait_us) as f64;
        if window_us >= period_us {
            return Err(ConfigError::invalid(
                "thresholds.state_wait_us",
                t.state_wait_us,
                format!(
                    "allowed: phase_lead_us + state_wait_us below the period of {period_us} us \
                     (1 / rate_hz); phase_lead_us is {}",
                    t.phase_lead_us
                ),
            ));
        }
        if self.scenario.trim().is_empty() {
            return Err(ConfigError::invalid(
                "scenario",
                "\"\"",
                format!(
                    "allowed: {} or a scenario file path",
                    auvms_scenario::builtin::NAMES.join(", ")
                ),
            ));
        }
        // The scenario is read here, so that --print-config refuses what serving would.
        auvms_scenario::load_scenario(&self.scenario)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_config_file_says_what_the_defaults_are() {
        assert_eq!(DaemonConfig::embedded().unwrap(), DaemonConfig::default());
    }

    /// A scratch file for one test, removed when dropped.
    struct Scratch(PathBuf);

    impl Scratch {
        fn new(name: &str, text: &str) -> Self {
            let path = std::env::temp_dir()
                .join(format!("auvms-daemon-config-{}-{name}", std::process::id()));
            std::fs::write(&path, text).unwrap();
            Self(path)
        }
    }

    impl Drop for Scratch {
        fn drop(&mut self) {
            let _ = std::fs::remove_file(&self.0);
        }
    }

    #[test]
    fn without_a_gains_file_the_built_in_gains_are_in_use() {
        let config = DaemonConfig::load_with_gains(None, None).unwrap();
        assert_eq!(config, DaemonConfig::default());
        assert_eq!(&config.controller.gains(), LawGains::builtin());
        assert!(config.gains_source().contains(BUILTIN_GAINS_NAME));
    }

    #[test]
    fn a_gains_file_lies_beneath_the_configs_own_gain_keys() {
        let gains = Scratch::new(
            "beneath-gains.toml",
            "[pid]\nki = [2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0]\n",
        );
        let config = Scratch::new(
            "beneath-config.toml",
            "[controller]\nkind = \"pid\"\n[controller.pid]\nkp = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\n",
        );
        let read = DaemonConfig::load_with_gains(Some(&config.0), Some(&gains.0)).unwrap();
        let pid = &read.controller.pid;
        assert_eq!((pid.kp[0], pid.ki[0]), (1.0, 2.0));
        // What the gains file leaves out is the untuned starting point, not the built-in set.
        assert_eq!(pid.kd, auvms_control::config::PidGains::default().kd);
        assert_eq!(read.gains_file.as_deref(), Some(gains.0.as_path()));
        // The config's key names the same file; the printed config reads back unchanged.
        let keyed = Scratch::new(
            "beneath-keyed.toml",
            &format!("gains_file = {:?}\n", gains.0.display().to_string()),
        );
        let by_key = DaemonConfig::load_with_gains(Some(&keyed.0), None).unwrap();
        assert_eq!(by_key.controller.pid.ki, pid.ki);
        let printed = Scratch::new("beneath-printed.toml", &by_key.to_toml());
        let back = DaemonConfig::load_with_gains(Some(&printed.0), None).unwrap();
        assert_eq!(back, by_key);
    }

    #[test]
    fn a_malformed_gains_file_is_refused_naming_the_file_and_the_key() {
        let gains = Scratch::new(
            "malformed-gains.toml",
            "[smadrc]\nw_0 = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\n",
        );
        let error = DaemonConfig::load_with_gains(None, Some(&gains.0))
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("malformed-gains.toml") && error.contains("smadrc.w_0"),
            "{error}"
        );
        let missing = DaemonConfig::load_with_gains(None, Some(Path::new("/nonexistent/g.toml")))
            .unwrap_err()
            .to_string();
        assert!(missing.contains("/nonexistent/g.toml"), "{missing}");
    }

    #[test]
    fn a_printed_config_reads_back_unchanged() {
        let config = DaemonConfig::default();
        let text = config.to_toml();
        let back = DaemonConfig::from_toml_str(&text, Path::new("printed")).unwrap();
        assert_eq!(back, config);
    }

    #[test]
    fn the_embedded_fail_safe_is_the_default_one() {
        let embedded = DaemonConfig::embedded().unwrap();
        assert_eq!(embedded.failsafe, FailSafeConfig::default());
        assert_eq!(embedded.failsafe.safe_command, SafeCommand::Hold);
    }

    #[test]
    fn fail_safe_keys_out_of_range_are_refused_naming_key_and_range() {
        for (text, key, range) in [
            ("[failsafe]\ndegraded_max_ms = 6000\n", "failsafe.degraded_max_ms", "[0, 5000]"),
            ("[failsafe]\nsafe_ramp_ms = 5001\n", "failsafe.safe_ramp_ms", "[0, 5000]"),
            (
                "[thresholds]\nplant_silent_ms = 150\n[failsafe]\ndegraded_max_ms = 100\nsafe_ramp_ms = 100\n",
                "failsafe.degraded_max_ms + failsafe.safe_ramp_ms",
                "[0, 150]",
            ),
        ] {
            let error = DaemonConfig::from_toml_str(text, Path::new("c.toml"))
                .unwrap_err()
                .to_string();
            assert!(
                error.contains("c.toml") && error.contains(key) && error.contains(range),
                "{error}"
            );
        }
    }

    #[test]
    fn an_unknown_safe_command_or_fail_safe_key_is_refused() {
        for (text, word) in [
            ("[failsafe]\nsafe_command = \"drift\"\n", "drift"),
            ("[failsafe]\nhold_ms = 5\n", "hold_ms"),
        ] {
            let error = DaemonConfig::from_toml_str(text, Path::new("c.toml"))
                .unwrap_err()
                .to_string();
            assert!(error.contains("c.toml") && error.contains(word), "{error}");
        }
        let zero = DaemonConfig::from_toml_str(
            "[failsafe]\nsafe_command = \"zero\"\n",
            Path::new("c.toml"),
        )
        .unwrap();
        assert_eq!(zero.failsafe.safe_command, SafeCommand::Zero);
    }

    #[test]
    fn external_reference_keys_are_read_and_checked_in_their_table() {
        let text = "reference_source = \"external\"\n[external_reference]\nstale_after_ms = 200\n";
        let config = DaemonConfig::from_toml_str(text, Path::new("c.toml")).unwrap();
        assert_eq!(config.reference_source, ReferenceSource::External);
        assert_eq!(config.external_reference.stale_after_ms, 200);
        for (text, needle) in [
            (
                "[external_reference]\nmax_tilt_rad = 2.0\n",
                "external_reference.max_tilt_rad",
            ),
            ("[external_reference]\nmax_speed = 1.0\n", "max_speed"),
        ] {
            let error = DaemonConfig::from_toml_str(text, Path::new("c.toml"))
                .unwrap_err()
                .to_string();
            assert!(
                error.contains("c.toml") && error.contains(needle),
                "{error}"
            );
        }
    }

    #[test]
    fn an_unknown_key_is_refused_with_its_name() {
        let error = DaemonConfig::from_toml_str("rate_hx = 1000.0\n", Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("c.toml") && error.contains("rate_hx"),
            "{error}"
        );
    }

    #[test]
    fn a_controller_gain_out_of_range_is_named_inside_its_table() {
        let text = "[controller]\nkind = \"smadrc\"\n[controller.smadrc]\nw_o = [-1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\n";
        let error = DaemonConfig::from_toml_str(text, Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(error.contains("controller.smadrc.w_o[0]"), "{error}");
    }

    #[test]
    fn a_sample_period_that_disagrees_with_the_rate_is_refused() {
        let error = DaemonConfig::from_toml_str("rate_hz = 500.0\n", Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(error.contains("controller.sample_period_s"), "{error}");
    }

    #[test]
    fn a_state_spin_beyond_a_quarter_period_is_refused_with_its_key() {
        let error =
            DaemonConfig::from_toml_str("[wait]\nstate_spin_us = 300\n", Path::new("c.toml"))
                .unwrap_err()
                .to_string();
        assert!(error.contains("wait.state_spin_us"), "{error}");
        let fitting = "[wait]\nstate_spin_us = 60\n";
        assert!(DaemonConfig::from_toml_str(fitting, Path::new("c.toml")).is_ok());
    }

    #[test]
    fn waits_that_overlap_the_next_tick_are_refused_naming_the_period() {
        let text = "rate_hz = 2000.0\n[controller]\nkind = \"fsmadrc\"\nsample_period_s = 0.0005\n";
        let error = DaemonConfig::from_toml_str(text, Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("thresholds.state_wait_us") && error.contains("500 us"),
            "{error}"
        );
        let fitting = format!("{text}[thresholds]\nphase_lead_us = 50\nstate_wait_us = 300\n");
        assert!(DaemonConfig::from_toml_str(&fitting, Path::new("c.toml")).is_ok());
    }
}
