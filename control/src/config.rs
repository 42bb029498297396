//! The controller config: which law runs and every law's gains, per channel.
//!
//! One file may carry the gains of every kind; `kind` picks the one that runs, so that runs
//! comparing the laws differ in one key. The gains are data: a gains file ([`LawGains`], the
//! shipped `gains/tuned.toml` built in) gives every law's, and a config's sections name only
//! the keys that differ from it. Every section present is checked, whether or not its kind
//! runs.
//!
//! ```toml
//! kind = "fsmadrc"              # fsmadrc | smadrc | ladrc | pid | cflc | ctpid
//! sample_period_s = 0.001
//! b0 = [1.28e-2, 8.76e-3, 9.00e-3, 0.208, 0.182, 0.124, 4.08, 10.7, 73.8]
//! # output_limits = [...]     # optional; the tighter of these and the actuator limits wins
//!
//! [fsmadrc]
//! c = [10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0]
//! ```
//!
//! Channel order is `q = [x, y, z, phi, theta, psi, th1, th2, th3]`; forces in N, torques in
//! N m, angles in rad.

use crate::CHANNELS;
use auvms_config::ConfigFile;
use std::path::Path;
use std::sync::OnceLock;

use auvms_config::{check_range, ConfigError};
use serde::{Deserialize, Serialize};

use super::sliding::DEFAULT_SURFACE_SLOPE;
use super::tuner::{FuzzyTuner, TunerRanges};

/// The control law that runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// SMADRC with the fuzzy tuner choosing `k` and `w_o` every tick (the paper's law).
    #[default]
    Fsmadrc,
    /// SMADRC with fixed `k` and `w_o` (ablation).
    Smadrc,
    /// PD on the observer estimates plus disturbance cancellation (ablation).
    Ladrc,
    /// PID per channel (baseline, eq. 55).
    Pid,
    /// Classic PD-type Mamdani fuzzy controller (baseline, eq. 55).
    Cflc,
    /// Computed-torque PID: PID on each channel's acceleration, mapped to forces through the
    /// nominal inertia `M(q)` plus the nominal restoring forces (the model-based baseline
    /// that gets the same nominal model as the ADRC family, [`crate::ctpid`]).
    #[serde(rename = "ctpid")]
    CtPid,
}

impl ControllerKind {
    pub const ALL: [ControllerKind; 6] = [
        Self::Fsmadrc,
        Self::Smadrc,
        Self::Ladrc,
        Self::Pid,
        Self::Cflc,
        Self::CtPid,
    ];

    /// Whether the law uses the nominal model (the ADRC family's input gains, the
    /// computed-torque PID's inertia and restoring forces), so that evaluating the nominal
    /// model for it is worth its time.
    pub fn uses_input_gains(self) -> bool {
        matches!(
            self,
            Self::Fsmadrc | Self::Smadrc | Self::Ladrc | Self::CtPid
        )
    }

    /// The name used in config files and telemetry.
    pub fn name(self) -> &'static str {
        match self {
            Self::Fsmadrc => "fsmadrc",
            Self::Smadrc => "smadrc",
            Self::Ladrc => "ladrc",
            Self::Pid => "pid",
            Self::Cflc => "cflc",
            Self::CtPid => "ctpid",
        }
    }

    /// The law of that [`Self::name`].
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|kind| kind.name() == name)
    }
}

impl std::fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Nominal input gains `b0_i = (M^-1)_ii` (1/kg for x, y, z; 1/(kg m^2) for the angles and
/// joints) of the default plant model at Task I's initial configuration, as
/// `auvms-plant b0 --q0 0.012,-4.71,-2.885,0,0,0,1.0472,0.5236,0.3491` prints them
/// (`default_b0_is_the_models_at_the_task1_start` keeps them in step with the model), which
/// are also Task I's largest along its reference. `auvms` runs every scenario with the largest
/// gains along its own reference (`auvms_tools::configs::b0_for_task`); a daemon started by
/// hand on another scenario should be given those in its config.
///
/// Not the paper's `1 / M_ii` (eq. 24): the other channels' accelerations that eq. 24 lumps
/// into the disturbance answer `u_i` within the same instant, so the gain the observer sees is
/// the inverse's diagonal; for joints 2 and 3 it is 4 to 5 times `1 / M_ii`, and an ADRC loop
/// whose true input gain exceeds twice its `b0` is unstable (docs/model.md).
pub const DEFAULT_B0: [f64; CHANNELS] = [
    1.281553e-2,
    8.761722e-3,
    9.001066e-3,
    2.077934e-1,
    1.824710e-1,
    1.242461e-1,
    4.077036,
    1.071287e1,
    7.383229e1,
];

/// Controller sample period, s: the loop's 1 kHz.
pub const DEFAULT_SAMPLE_PERIOD_S: f64 = 1e-3;

/// The fuzzy tuner's output at `e = e_dot = 0` with the paper's ranges (docs/controllers.md):
/// `k = 1 + 14 * 5/6 = 12.667`, `w_o = 400 + 800/6 = 533.33`. The fixed-gain ablations use
/// these, so they differ from FSMADRC only while errors are large.
pub const TUNER_K_AT_ZERO_ERROR: f64 = 1.0 + 14.0 * 5.0 / 6.0;
pub const TUNER_W_O_AT_ZERO_ERROR: f64 = 400.0 + 800.0 / 6.0;

/// Closed-loop bandwidth of the shipped baselines' tuning, rad/s: the same as the sliding
/// surface slope `c = 10`, so the baselines and SMADRC aim at comparable tracking speed.
pub const BASELINE_BANDWIDTH_RAD_S: f64 = 10.0;

/// The derivative filter time constant of the shipped PID and CFLC, s (a tenth of the
/// closed-loop time constant).
pub const DEFAULT_DERIVATIVE_FILTER_S: f64 = 0.01;

const fn per_channel(value: f64) -> [f64; CHANNELS] {
    [value; CHANNELS]
}

/// Where the ADRC family's input gains `b0` come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum InputGainMode {
    /// Every tick from the nominal model at the measured configuration, with the payload the
    /// scenario says the arm holds: `b0_i = (M(q)^-1)_ii` (eq. 16, 24; `crate::input_gain`).
    Model,
    /// The nominal model's full inertia: the observers see the inputs' nominal
    /// accelerations `M(q)^-1 u` and the laws' accelerations become forces through `M(q)`
    /// (`adrc` module docs). PID and CFLC are unaffected. The default: with the payload held,
    /// diagonal gains leave the joints and the attitude coupled through the inertia, and the
    /// loops ring unless the observers run several times faster (docs/results.md).
    #[default]
    Decoupled,
    /// The constant `b0` of the config (the paper's ablation: one configuration, no payload).
    Fixed,
}

/// Which law runs, and the gains of all of them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerConfig {
    pub kind: ControllerKind,
    /// Sample period `h`, s. Allowed: [1e-5, 0.1]. Default 0.001.
    #[serde(default = "default_sample_period")]
    pub sample_period_s: f64,
    /// Nominal input gain `b0_i = (M^-1)_ii` per channel (eq. 24, see [`DEFAULT_B0`]), used by the
    /// ADRC family.
    /// Allowed: each in [1e-9, 1e9]. Default [`DEFAULT_B0`].
    #[serde(default = "default_b0")]
    pub b0: [f64; CHANNELS],
    /// `"decoupled"` (default): the inputs go through the nominal inertia `M(q)`; `"model"`:
    /// `b0` follows the nominal model's `(M(q)^-1)_ii` every tick; in both the `b0` array is
    /// unused. `"fixed"`: the `b0` array throughout (the paper's ablation). (A key of its own, not a
    /// string value of `b0`, which already holds the fixed gains.)
    #[serde(default)]
    pub b0_mode: InputGainMode,
    /// The controller's nominal model file for `b0_mode = "model"` (a model file like the
    /// plant's). Default: the embedded default model, the same the plant starts from.
    #[serde(default)]
    pub nominal_model: Option<std::path::PathBuf>,
    /// Optional extra output limits `|u_i| <= limit_i` (N, N m). The controller clamps to the
    /// tighter of these and the actuator limits its caller passes (the scenario's): asking for
    /// more than the actuator gives is never useful, and a config may restrict further for a
    /// cautious first run. Allowed: each in (0, 1e9].
    #[serde(default)]
    pub output_limits: Option<[f64; CHANNELS]>,
    #[serde(default = "builtin_fsmadrc", deserialize_with = "fsmadrc_over_builtin")]
    pub fsmadrc: FsmadrcGains,
    #[serde(default = "builtin_smadrc", deserialize_with = "smadrc_over_builtin")]
    pub smadrc: SmadrcGains,
    #[serde(default = "builtin_ladrc", deserialize_with = "ladrc_over_builtin")]
    pub ladrc: LadrcGains,
    #[serde(default = "builtin_pid", deserialize_with = "pid_over_builtin")]
    pub pid: PidGains,
    #[serde(default = "builtin_cflc", deserialize_with = "cflc_over_builtin")]
    pub cflc: CflcGains,
    #[serde(default = "builtin_ctpid", deserialize_with = "ctpid_over_builtin")]
    pub ctpid: CtPidGains,
}

fn default_sample_period() -> f64 {
    DEFAULT_SAMPLE_PERIOD_S
}

fn default_b0() -> [f64; CHANNELS] {
    DEFAULT_B0
}

/// The shipped gains file, `gains/tuned.toml` (what `auvms tune` found; docs/results.md
/// records the commands, budgets and costs), built in so that an installed binary always has
/// it: the gains of every config's sections and keys the config leaves out, unless a gains file
/// is read in its place ([`ControllerConfig::over_gains`]).
pub const BUILTIN_GAINS_TOML: &str = include_str!("../../gains/tuned.toml");
/// The name under which errors in [`BUILTIN_GAINS_TOML`] are reported.
pub const BUILTIN_GAINS_NAME: &str = "gains/tuned.toml";

/// The name of the built-in [`BUILTIN_GAINS_TOML`] where a gains file's path may stand.
pub const TUNED_GAINS: &str = "tuned";
/// The name of the built-in [`PAPER_GAINS_TOML`] where a gains file's path may stand.
pub const PAPER_GAINS: &str = "paper";

/// The paper's settings as a gains file, `gains/paper.toml` (FSMADRC written out; the other
/// sections at their untuned starting points).
pub const PAPER_GAINS_TOML: &str = include_str!("../../gains/paper.toml");

/// Every law's gains, as a gains file holds them (`gains/tuned.toml`): one section per law.
/// A section or key the file leaves out takes its untuned starting point (the gain type's
/// `Default`: the paper's settings for FSMADRC, SMADRC and LADRC, pole placement for PID and
/// CFLC); unknown sections and keys are refused.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LawGains {
    pub fsmadrc: FsmadrcGains,
    pub smadrc: SmadrcGains,
    pub ladrc: LadrcGains,
    pub pid: PidGains,
    pub cflc: CflcGains,
    pub ctpid: CtPidGains,
}

impl LawGains {
    /// The built-in gains ([`BUILTIN_GAINS_TOML`]), read once. A test
    /// (`the_built_in_gains_file_is_valid_and_supplies_the_shipped_gains`) keeps the file
    /// valid, so that reading it cannot fail in a built binary.
    pub fn builtin() -> &'static Self {
        static BUILTIN: OnceLock<LawGains> = OnceLock::new();
        BUILTIN.get_or_init(|| {
            Self::from_toml_str(BUILTIN_GAINS_TOML, Path::new(BUILTIN_GAINS_NAME))
                .unwrap_or_else(|e| panic!("the built-in gains are invalid: {e}"))
        })
    }

    /// The paper's settings ([`PAPER_GAINS_TOML`]).
    pub fn paper() -> Self {
        Self::from_toml_str(PAPER_GAINS_TOML, Path::new("gains/paper.toml"))
            .unwrap_or_else(|e| panic!("the built-in paper gains are invalid: {e}"))
    }

    /// The built-in sets by name, `tuned` ([`Self::builtin`]) and `paper` ([`Self::paper`]);
    /// any other name is a gains file's path.
    pub fn named_or_load(name_or_path: &Path) -> Result<Self, ConfigError> {
        match name_or_path.to_str() {
            Some(TUNED_GAINS) => Ok(Self::builtin().clone()),
            Some(PAPER_GAINS) => Ok(Self::paper()),
            _ => Self::load(name_or_path),
        }
    }

    /// The gains file as `auvms tune --write` writes it: `notes` as comment lines (how the
    /// gains were found), then every section.
    pub fn to_file_text(&self, notes: &[String]) -> Result<String, toml::ser::Error> {
        let mut text: String = notes.iter().map(|note| format!("# {note}\n")).collect();
        if !text.is_empty() {
            text.push('\n');
        }
        text.push_str(&toml::to_string(self)?);
        Ok(text)
    }

    /// `config`'s section of the law it runs, in place of this set's.
    pub fn set_section_of(&mut self, config: &ControllerConfig) {
        match config.kind {
            ControllerKind::Fsmadrc => self.fsmadrc = config.fsmadrc.clone(),
            ControllerKind::Smadrc => self.smadrc = config.smadrc.clone(),
            ControllerKind::Ladrc => self.ladrc = config.ladrc.clone(),
            ControllerKind::Pid => self.pid = config.pid.clone(),
            ControllerKind::Cflc => self.cflc = config.cflc.clone(),
            ControllerKind::CtPid => self.ctpid = config.ctpid.clone(),
        }
    }
}

impl ConfigFile for LawGains {
    fn validate(&self) -> Result<(), ConfigError> {
        self.fsmadrc.validate()?;
        self.smadrc.validate()?;
        self.ladrc.validate()?;
        self.pid.validate()?;
        self.cflc.validate()?;
        self.ctpid.validate()
    }
}

/// A gains section as a config gives it, `given` (the keys it names), over `base` for the
/// keys it leaves out (so `[pid] kp = [...]` keeps the base's `ki` and `kd`).
fn over<T>(base: &T, given: toml::Table) -> Result<T, String>
where
    T: Serialize + serde::de::DeserializeOwned,
{
    let mut merged = toml::Table::try_from(base).map_err(|e| e.to_string())?;
    merged.extend(given);
    toml::Value::Table(merged)
        .try_into()
        .map_err(|e: toml::de::Error| e.to_string())
}

/// A config's gains section over the built-in one's.
fn over_builtin<'de, D, T>(deserializer: D, builtin: &T) -> Result<T, D::Error>
where
    D: serde::Deserializer<'de>,
    T: Serialize + serde::de::DeserializeOwned,
{
    let given = toml::Table::deserialize(deserializer)?;
    over(builtin, given).map_err(serde::de::Error::custom)
}

fn builtin_fsmadrc() -> FsmadrcGains {
    LawGains::builtin().fsmadrc.clone()
}

fn builtin_smadrc() -> SmadrcGains {
    LawGains::builtin().smadrc.clone()
}

fn builtin_ladrc() -> LadrcGains {
    LawGains::builtin().ladrc.clone()
}

fn builtin_pid() -> PidGains {
    LawGains::builtin().pid.clone()
}

fn builtin_cflc() -> CflcGains {
    LawGains::builtin().cflc.clone()
}

fn builtin_ctpid() -> CtPidGains {
    LawGains::builtin().ctpid.clone()
}

fn fsmadrc_over_builtin<'de, D: serde::Deserializer<'de>>(d: D) -> Result<FsmadrcGains, D::Error> {
    over_builtin(d, &LawGains::builtin().fsmadrc)
}

fn smadrc_over_builtin<'de, D: serde::Deserializer<'de>>(d: D) -> Result<SmadrcGains, D::Error> {
    over_builtin(d, &LawGains::builtin().smadrc)
}

fn ladrc_over_builtin<'de, D: serde::Deserializer<'de>>(d: D) -> Result<LadrcGains, D::Error> {
    over_builtin(d, &LawGains::builtin().ladrc)
}

fn pid_over_builtin<'de, D: serde::Deserializer<'de>>(d: D) -> Result<PidGains, D::Error> {
    over_builtin(d, &LawGains::builtin().pid)
}

fn cflc_over_builtin<'de, D: serde::Deserializer<'de>>(d: D) -> Result<CflcGains, D::Error> {
    over_builtin(d, &LawGains::builtin().cflc)
}

fn ctpid_over_builtin<'de, D: serde::Deserializer<'de>>(d: D) -> Result<CtPidGains, D::Error> {
    over_builtin(d, &LawGains::builtin().ctpid)
}

/// FSMADRC: the sliding surface and the tuner's ranges per channel (paper sections 3.2, 5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FsmadrcGains {
    /// Sliding surface slope `c`, 1/s. Allowed: (0, 1e4]. Default 10.
    pub c: [f64; CHANNELS],
    /// Tuner input range of `e = r - y`: `[-e_max, e_max]` (m, rad). Allowed: (0, 1e6].
    /// Default 0.3.
    pub e_max: [f64; CHANNELS],
    /// Tuner input range of `e_dot`: `[-e_dot_max, e_dot_max]` (m/s, rad/s). Allowed:
    /// (0, 1e6]. Default 3.
    pub e_dot_max: [f64; CHANNELS],
    /// Sliding gain range, 1/s. Allowed: `0.5 < k_min < k_max <= 1e4` (Theorem 1 needs
    /// `k > 1/2`). Default [1, 15].
    pub k_min: [f64; CHANNELS],
    pub k_max: [f64; CHANNELS],
    /// Observer bandwidth range, rad/s. Allowed: `0 < w_o_min < w_o_max <= 1e5`.
    /// Default [400, 1200].
    pub w_o_min: [f64; CHANNELS],
    pub w_o_max: [f64; CHANNELS],
}

impl Default for FsmadrcGains {
    fn default() -> Self {
        let paper = TunerRanges::default();
        Self {
            c: per_channel(DEFAULT_SURFACE_SLOPE),
            e_max: per_channel(paper.e_max),
            e_dot_max: per_channel(paper.e_dot_max),
            k_min: per_channel(paper.k_min),
            k_max: per_channel(paper.k_max),
            w_o_min: per_channel(paper.w_o_min),
            w_o_max: per_channel(paper.w_o_max),
        }
    }
}

impl FsmadrcGains {
    /// The paper's settings (section 5): `c = 10`, `e` in [-0.3, 0.3], `e_dot` in [-3, 3],
    /// `k` in [1, 15], `w_o` in [400, 1200] rad/s on every channel, untuned (also written out
    /// in `gains/paper.toml`). The shipped gains are `gains/tuned.toml`'s.
    pub fn paper() -> Self {
        Self::default()
    }

    /// SMADRC's gains for FSMADRC with its tuner frozen at its resting output (its output at
    /// zero error and error rate, [`FuzzyTuner::resting`]): the same `c`, and per channel the
    /// resting `k` and `w_o`.
    pub fn frozen_tuner(&self) -> SmadrcGains {
        let resting: [_; CHANNELS] =
            std::array::from_fn(|i| FuzzyTuner::new(&self.ranges(i)).resting());
        SmadrcGains {
            c: self.c,
            k: resting.map(|g| g.k),
            w_o: resting.map(|g| g.w_o),
        }
    }

    /// Channel `i`'s tuner ranges.
    pub fn ranges(&self, i: usize) -> TunerRanges {
        TunerRanges {
            e_max: self.e_max[i],
            e_dot_max: self.e_dot_max[i],
            k_min: self.k_min[i],
            k_max: self.k_max[i],
            w_o_min: self.w_o_min[i],
            w_o_max: self.w_o_max[i],
        }
    }
}

/// SMADRC with fixed gains (eq. 32-33).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SmadrcGains {
    /// Sliding surface slope `c`, 1/s. Allowed: (0, 1e4]. Default 10.
    pub c: [f64; CHANNELS],
    /// Sliding gain `k`, 1/s. Allowed: (0.5, 1e4] (Theorem 1 needs `k > 1/2`).
    /// Default [`TUNER_K_AT_ZERO_ERROR`].
    pub k: [f64; CHANNELS],
    /// Observer bandwidth, rad/s. Allowed: (0, 1e5]. Default [`TUNER_W_O_AT_ZERO_ERROR`].
    pub w_o: [f64; CHANNELS],
}

impl SmadrcGains {
    /// The ablation's untuned gains: the paper's `c` and the tuner's output at zero error.
    pub fn paper() -> Self {
        Self::default()
    }
}

impl Default for SmadrcGains {
    fn default() -> Self {
        Self {
            c: per_channel(DEFAULT_SURFACE_SLOPE),
            k: per_channel(TUNER_K_AT_ZERO_ERROR),
            w_o: per_channel(TUNER_W_O_AT_ZERO_ERROR),
        }
    }
}

/// LADRC: `u = (kp (y_d - z1) + kd (y_d' - z2) + y_d'' - z3) / b0` with `kp = w_c^2`,
/// `kd = 2 w_c` (Gao 2003).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LadrcGains {
    /// Controller bandwidth `w_c` (a double closed-loop pole at `-w_c`), rad/s.
    /// Allowed: (0, 1e4]. Default 10.
    pub w_c: [f64; CHANNELS],
    /// Observer bandwidth, rad/s. Allowed: (0, 1e5]. Default [`TUNER_W_O_AT_ZERO_ERROR`].
    pub w_o: [f64; CHANNELS],
}

impl LadrcGains {
    /// The ablation's untuned gains: `w_c = 10` rad/s and the tuner's `w_o` at zero error.
    pub fn paper() -> Self {
        Self::default()
    }
}

impl Default for LadrcGains {
    fn default() -> Self {
        Self {
            w_c: per_channel(BASELINE_BANDWIDTH_RAD_S),
            w_o: per_channel(TUNER_W_O_AT_ZERO_ERROR),
        }
    }
}

/// PID per channel (eq. 55), `u = kp e + ki int(e) + kd (y_d' - filtered y')`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PidGains {
    /// Proportional gain, N/m or N m/rad. Allowed: [0, 1e9].
    pub kp: [f64; CHANNELS],
    /// Integral gain, N/(m s) or N m/(rad s). Allowed: [0, 1e9].
    pub ki: [f64; CHANNELS],
    /// Derivative gain, N s/m or N m s/rad. Allowed: [0, 1e9].
    pub kd: [f64; CHANNELS],
    /// Time constant of the derivative's first-order filter, s. Allowed: [0, 10].
    /// Default [`DEFAULT_DERIVATIVE_FILTER_S`].
    pub derivative_filter_s: [f64; CHANNELS],
}

impl Default for PidGains {
    /// Pole placement on the nominal double integrator `y'' = b0 u` with the shipped [`DEFAULT_B0`]:
    /// a triple closed-loop pole at `-w`, `w = 10 rad/s` ([`PidGains::pole_placement`]). A
    /// starting point for the optimiser that tunes the baselines (docs/controllers.md).
    fn default() -> Self {
        Self::pole_placement(&DEFAULT_B0, BASELINE_BANDWIDTH_RAD_S)
    }
}

impl PidGains {
    /// `(s + w)^3 = s^3 + b0 kd s^2 + b0 kp s + b0 ki`: `kp = 3 w^2 / b0`, `ki = w^3 / b0`,
    /// `kd = 3 w / b0`.
    pub fn pole_placement(b0: &[f64; CHANNELS], w: f64) -> Self {
        Self {
            kp: b0.map(|b| 3.0 * w * w / b),
            ki: b0.map(|b| w * w * w / b),
            kd: b0.map(|b| 3.0 * w / b),
            derivative_filter_s: per_channel(DEFAULT_DERIVATIVE_FILTER_S),
        }
    }
}

/// The classic PD-type Mamdani fuzzy controller, `u = u_bias + K_c U(e / e_max, e_dot /
/// e_dot_max)` with `U` in [-1, 1] (eq. 55).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CflcGains {
    /// Error at which the `e` input saturates (m, rad). Allowed: (0, 1e6]. Default 0.3.
    pub e_max: [f64; CHANNELS],
    /// Error rate at which the `e_dot` input saturates (m/s, rad/s). Allowed: (0, 1e6].
    /// Default 3.
    pub e_dot_max: [f64; CHANNELS],
    /// Output scaling `K_c` (N, N m). Allowed: (0, 1e9]. Default `e_max w^2 / b0` with
    /// `w = 10 rad/s` and [`DEFAULT_B0`]: near zero the rule base is close to the linear
    /// PD `K_c (e / e_max + e_dot / e_dot_max)`, which then places the closed-loop poles of
    /// `y'' = b0 u` at `w_n = 10 rad/s`, `zeta = 0.5`.
    pub k_c: [f64; CHANNELS],
    /// Time constant of the error-rate filter, s. Allowed: [0, 10].
    /// Default [`DEFAULT_DERIVATIVE_FILTER_S`].
    pub derivative_filter_s: [f64; CHANNELS],
}

impl Default for CflcGains {
    fn default() -> Self {
        let e_max = TunerRanges::default().e_max;
        let w = BASELINE_BANDWIDTH_RAD_S;
        Self {
            e_max: per_channel(e_max),
            e_dot_max: per_channel(TunerRanges::default().e_dot_max),
            k_c: DEFAULT_B0.map(|b| e_max * w * w / b),
            derivative_filter_s: per_channel(DEFAULT_DERIVATIVE_FILTER_S),
        }
    }
}

/// The computed-torque PID per channel ([`crate::ctpid`]),
/// `u = M(q) (y_d'' + kd (y_d' - filtered y') + kp e + ki int(e)) + n(q)`: the gains act on
/// accelerations, so the same gains give the same error dynamics on every channel whatever
/// its inertia.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CtPidGains {
    /// Proportional gain, 1/s^2. Allowed: [0, 1e9].
    pub kp: [f64; CHANNELS],
    /// Integral gain, 1/s^3. Allowed: [0, 1e9].
    pub ki: [f64; CHANNELS],
    /// Derivative gain, 1/s. Allowed: [0, 1e9].
    pub kd: [f64; CHANNELS],
    /// Time constant of the derivative's first-order filter, s. Allowed: [0, 10].
    /// Default [`DEFAULT_DERIVATIVE_FILTER_S`].
    pub derivative_filter_s: [f64; CHANNELS],
}

impl Default for CtPidGains {
    /// A triple pole of the error dynamics at `-w`, `w = 10 rad/s`
    /// ([`CtPidGains::pole_placement`]), the PID's starting point on a unit input gain.
    fn default() -> Self {
        Self::pole_placement(BASELINE_BANDWIDTH_RAD_S)
    }
}

impl CtPidGains {
    /// The nominal error dynamics `e^(3) + kd e'' + kp e' + ki e = 0` with a triple pole at
    /// `-w`: [`PidGains::pole_placement`] on the unit input gain the inertia leaves,
    /// `kp = 3 w^2`, `ki = w^3`, `kd = 3 w`.
    pub fn pole_placement(w: f64) -> Self {
        let pid = PidGains::pole_placement(&per_channel(1.0), w);
        Self {
            kp: pid.kp,
            ki: pid.ki,
            kd: pid.kd,
            derivative_filter_s: pid.derivative_filter_s,
        }
    }
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self::default_for(ControllerKind::default())
    }
}

impl ControllerConfig {
    /// The shipped config running `kind`, with the built-in gains ([`LawGains::builtin`]).
    pub fn default_for(kind: ControllerKind) -> Self {
        Self {
            kind,
            sample_period_s: DEFAULT_SAMPLE_PERIOD_S,
            b0: DEFAULT_B0,
            b0_mode: InputGainMode::default(),
            nominal_model: None,
            output_limits: None,
            fsmadrc: builtin_fsmadrc(),
            smadrc: builtin_smadrc(),
            ladrc: builtin_ladrc(),
            pid: builtin_pid(),
            cflc: builtin_cflc(),
            ctpid: builtin_ctpid(),
        }
    }

    /// Every law's gains of this config, as a gains file holds them.
    pub fn gains(&self) -> LawGains {
        LawGains {
            fsmadrc: self.fsmadrc.clone(),
            smadrc: self.smadrc.clone(),
            ladrc: self.ladrc.clone(),
            pid: self.pid.clone(),
            cflc: self.cflc.clone(),
            ctpid: self.ctpid.clone(),
        }
    }

    /// This config with every law's gains from `gains`.
    pub fn with_gains(self, gains: &LawGains) -> Self {
        Self {
            fsmadrc: gains.fsmadrc.clone(),
            smadrc: gains.smadrc.clone(),
            ladrc: gains.ladrc.clone(),
            pid: gains.pid.clone(),
            cflc: gains.cflc.clone(),
            ctpid: gains.ctpid.clone(),
            ..self
        }
    }

    /// This config, read from a file whose controller table is `given`, with `gains` beneath
    /// it in place of the built-in gains: every section is `gains`' with the keys `given`
    /// names on top (`[pid] kp = [...]` keeps the gains file's `ki` and `kd`). The keys given
    /// were checked when the file was read; validate the result, whose ranges may now mix the
    /// two files.
    pub fn over_gains(
        self,
        gains: &LawGains,
        given: Option<&toml::Table>,
    ) -> Result<Self, ConfigError> {
        let given = |name: &str| {
            given
                .and_then(|table| table.get(name))
                .and_then(toml::Value::as_table)
                .cloned()
                .unwrap_or_default()
        };
        fn section<T>(name: &str, base: &T, given: toml::Table) -> Result<T, ConfigError>
        where
            T: Serialize + serde::de::DeserializeOwned,
        {
            over(base, given).map_err(|message| ConfigError::Parse {
                path: std::path::PathBuf::new(),
                message: format!("key `{name}`: {message}"),
            })
        }
        Ok(Self {
            fsmadrc: section("fsmadrc", &gains.fsmadrc, given("fsmadrc"))?,
            smadrc: section("smadrc", &gains.smadrc, given("smadrc"))?,
            ladrc: section("ladrc", &gains.ladrc, given("ladrc"))?,
            pid: section("pid", &gains.pid, given("pid"))?,
            cflc: section("cflc", &gains.cflc, given("cflc"))?,
            ctpid: section("ctpid", &gains.ctpid, given("ctpid"))?,
            ..self
        })
    }

    /// This config with the untuned (paper) gains of FSMADRC, SMADRC and LADRC in place of the
    /// shipped ones, for comparing the two sets (`auvms run --gains paper`).
    pub fn with_paper_gains(mut self) -> Self {
        self.fsmadrc = FsmadrcGains::paper();
        self.smadrc = SmadrcGains::paper();
        self.ladrc = LadrcGains::paper();
        self
    }

    /// This config running SMADRC with its FSMADRC section's tuner frozen at rest
    /// ([`FsmadrcGains::frozen_tuner`]): the ablation that tells the tuner's part from the
    /// rest of FSMADRC.
    pub fn with_frozen_tuner(self) -> Self {
        Self {
            kind: ControllerKind::Smadrc,
            smadrc: self.fsmadrc.frozen_tuner(),
            ..self
        }
    }

    /// The limits the controller clamps to: per channel the tighter of `output_limits` and
    /// `actuator_limits`. Checks the actuator limits (finite, positive).
    pub fn effective_limits(
        &self,
        actuator_limits: &[f64; CHANNELS],
    ) -> Result<[f64; CHANNELS], ConfigError> {
        each("actuator_limits", actuator_limits, f64::MIN_POSITIVE, 1e9)?;
        Ok(std::array::from_fn(|i| match self.output_limits {
            Some(limits) => limits[i].min(actuator_limits[i]),
            None => actuator_limits[i],
        }))
    }
}

/// `check_range` on every channel, the key suffixed with its index (`pid.kp[3]`).
fn each(key: &str, values: &[f64; CHANNELS], min: f64, max: f64) -> Result<(), ConfigError> {
    for (i, &v) in values.iter().enumerate() {
        check_range(&format!("{key}[{i}]"), v, min, max)?;
    }
    Ok(())
}

/// The sliding gain's floor: the paper's Theorem 1 bounds the tracking error only for
/// `k > 1/2`, so a gain at or below it (or a tuner range reaching below it) is refused.
fn theorem_1(key: &str, k: &[f64; CHANNELS]) -> Result<(), ConfigError> {
    for (i, &k) in k.iter().enumerate() {
        if !(k > 0.5 && k <= 1e4) {
            return Err(ConfigError::invalid(
                format!("{key}[{i}]"),
                k,
                "allowed: (0.5, 1e4] (Theorem 1 needs the sliding gain k > 1/2)",
            ));
        }
    }
    Ok(())
}

/// A fuzzy output range must not be empty: `upper[i] > lower[i]`.
fn increasing(
    lower_key: &str,
    lower: &[f64; CHANNELS],
    upper_key: &str,
    upper: &[f64; CHANNELS],
) -> Result<(), ConfigError> {
    match (0..CHANNELS).find(|&i| upper[i] <= lower[i]) {
        Some(i) => Err(ConfigError::invalid(
            format!("{upper_key}[{i}]"),
            upper[i],
            format!(
                "allowed: greater than {lower_key}[{i}] = {} (the range must not be empty)",
                lower[i]
            ),
        )),
        None => Ok(()),
    }
}

impl ConfigFile for ControllerConfig {
    fn validate(&self) -> Result<(), ConfigError> {
        check_range("sample_period_s", self.sample_period_s, 1e-5, 0.1)?;
        each("b0", &self.b0, 1e-9, 1e9)?;
        if let Some(limits) = &self.output_limits {
            each("output_limits", limits, f64::MIN_POSITIVE, 1e9)?;
        }

        self.fsmadrc.validate()?;
        self.smadrc.validate()?;
        self.ladrc.validate()?;
        self.pid.validate()?;
        self.cflc.validate()?;
        self.ctpid.validate()?;
        Ok(())
    }
}

impl FsmadrcGains {
    /// Checks every gain against its allowed range; keys are named `fsmadrc.c[3]`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let f = self;
        each("fsmadrc.c", &f.c, f64::MIN_POSITIVE, 1e4)?;
        each("fsmadrc.e_max", &f.e_max, f64::MIN_POSITIVE, 1e6)?;
        each("fsmadrc.e_dot_max", &f.e_dot_max, f64::MIN_POSITIVE, 1e6)?;
        theorem_1("fsmadrc.k_min", &f.k_min)?;
        each("fsmadrc.k_max", &f.k_max, 0.0, 1e4)?;
        increasing("fsmadrc.k_min", &f.k_min, "fsmadrc.k_max", &f.k_max)?;
        each("fsmadrc.w_o_min", &f.w_o_min, f64::MIN_POSITIVE, 1e5)?;
        each("fsmadrc.w_o_max", &f.w_o_max, f64::MIN_POSITIVE, 1e5)?;
        increasing("fsmadrc.w_o_min", &f.w_o_min, "fsmadrc.w_o_max", &f.w_o_max)
    }
}

impl SmadrcGains {
    /// Checks every gain against its allowed range; keys are named `smadrc.k[3]`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        each("smadrc.c", &self.c, f64::MIN_POSITIVE, 1e4)?;
        theorem_1("smadrc.k", &self.k)?;
        each("smadrc.w_o", &self.w_o, f64::MIN_POSITIVE, 1e5)
    }
}

impl LadrcGains {
    /// Checks every gain against its allowed range; keys are named `ladrc.w_c[3]`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        each("ladrc.w_c", &self.w_c, f64::MIN_POSITIVE, 1e4)?;
        each("ladrc.w_o", &self.w_o, f64::MIN_POSITIVE, 1e5)
    }
}

/// The ranges of a PID section's arrays `kp`, `ki`, `kd`, `derivative_filter_s`, in that
/// order; keys are named `{section}.kp[3]`.
fn pid_ranges(section: &str, arrays: [&[f64; CHANNELS]; 4]) -> Result<(), ConfigError> {
    let [kp, ki, kd, filter] = arrays;
    each(&format!("{section}.kp"), kp, 0.0, 1e9)?;
    each(&format!("{section}.ki"), ki, 0.0, 1e9)?;
    each(&format!("{section}.kd"), kd, 0.0, 1e9)?;
    each(&format!("{section}.derivative_filter_s"), filter, 0.0, 10.0)
}

impl PidGains {
    /// Checks every gain against its allowed range; keys are named `pid.kp[3]`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        pid_ranges(
            "pid",
            [&self.kp, &self.ki, &self.kd, &self.derivative_filter_s],
        )
    }
}

impl CtPidGains {
    /// Checks every gain against its allowed range; keys are named `ctpid.kp[3]`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        pid_ranges(
            "ctpid",
            [&self.kp, &self.ki, &self.kd, &self.derivative_filter_s],
        )
    }
}

impl CflcGains {
    /// Checks every gain against its allowed range; keys are named `cflc.k_c[3]`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        each("cflc.e_max", &self.e_max, f64::MIN_POSITIVE, 1e6)?;
        each("cflc.e_dot_max", &self.e_dot_max, f64::MIN_POSITIVE, 1e6)?;
        each("cflc.k_c", &self.k_c, f64::MIN_POSITIVE, 1e9)?;
        each(
            "cflc.derivative_filter_s",
            &self.derivative_filter_s,
            0.0,
            10.0,
        )
    }
}
