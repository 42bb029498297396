//! The controller config: which law runs and every law's gains, per channel.
//!
//! One file may carry the gains of every kind; `kind` picks the one that runs, so that runs
//! comparing the laws differ in one key. Sections left out take the defaults below, and every
//! section present is checked, whether or not its kind runs.
//!
//! ```toml
//! kind = "fsmadrc"              # fsmadrc | smadrc | ladrc | pid | cflc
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
use std::sync::OnceLock;

use auvms_config::{check_range, ConfigError};
use serde::{Deserialize, Serialize};

use super::sliding::DEFAULT_SURFACE_SLOPE;
use super::tuner::TunerRanges;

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
}

impl ControllerKind {
    pub const ALL: [ControllerKind; 5] = [
        Self::Fsmadrc,
        Self::Smadrc,
        Self::Ladrc,
        Self::Pid,
        Self::Cflc,
    ];

    /// Whether the law uses the input gains `b0` (the ADRC family), so that evaluating the
    /// nominal model for it is worth its time.
    pub fn uses_input_gains(self) -> bool {
        matches!(self, Self::Fsmadrc | Self::Smadrc | Self::Ladrc)
    }

    /// The name used in config files and telemetry.
    pub fn name(self) -> &'static str {
        match self {
            Self::Fsmadrc => "fsmadrc",
            Self::Smadrc => "smadrc",
            Self::Ladrc => "ladrc",
            Self::Pid => "pid",
            Self::Cflc => "cflc",
        }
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
    #[serde(default = "shipped_fsmadrc", deserialize_with = "fsmadrc_over_shipped")]
    pub fsmadrc: FsmadrcGains,
    #[serde(default = "shipped_smadrc", deserialize_with = "smadrc_over_shipped")]
    pub smadrc: SmadrcGains,
    #[serde(default = "shipped_ladrc", deserialize_with = "ladrc_over_shipped")]
    pub ladrc: LadrcGains,
    #[serde(default = "shipped_pid", deserialize_with = "pid_over_shipped")]
    pub pid: PidGains,
    #[serde(default = "shipped_cflc", deserialize_with = "cflc_over_shipped")]
    pub cflc: CflcGains,
}

fn default_sample_period() -> f64 {
    DEFAULT_SAMPLE_PERIOD_S
}

fn default_b0() -> [f64; CHANNELS] {
    DEFAULT_B0
}

/// The gains `auvms tune` found (`tuned.toml` beside this file; docs/results.md records the
/// commands, budgets and costs). They are the shipped defaults of the sections the file has;
/// a section it lacks takes its gain type's `Default`: the untuned starting point the optimiser
/// begins from, the paper's settings for FSMADRC, SMADRC and LADRC (their `paper()`).
pub const TUNED_TOML: &str = include_str!("tuned.toml");

/// The sections of [`TUNED_TOML`]. A separate type (not a `ControllerConfig`) so that reading
/// it never asks for the shipped defaults it defines.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TunedSections {
    /// The kind `auvms tune --write` last wrote; informative only.
    #[serde(default)]
    pub kind: Option<ControllerKind>,
    pub fsmadrc: Option<FsmadrcGains>,
    pub smadrc: Option<SmadrcGains>,
    pub ladrc: Option<LadrcGains>,
    pub pid: Option<PidGains>,
    pub cflc: Option<CflcGains>,
}

impl TunedSections {
    /// The embedded tuned gains. A malformed file (which `the_tuned_gains_file_parses` rules
    /// out) leaves every section at its untuned default rather than failing at start-up.
    pub fn shipped() -> &'static Self {
        static TUNED: OnceLock<TunedSections> = OnceLock::new();
        TUNED.get_or_init(|| toml::from_str(TUNED_TOML).unwrap_or_default())
    }
}

fn shipped_fsmadrc() -> FsmadrcGains {
    TunedSections::shipped().fsmadrc.clone().unwrap_or_default()
}

fn shipped_smadrc() -> SmadrcGains {
    TunedSections::shipped().smadrc.clone().unwrap_or_default()
}

fn shipped_ladrc() -> LadrcGains {
    TunedSections::shipped().ladrc.clone().unwrap_or_default()
}

fn shipped_pid() -> PidGains {
    TunedSections::shipped().pid.clone().unwrap_or_default()
}

fn shipped_cflc() -> CflcGains {
    TunedSections::shipped().cflc.clone().unwrap_or_default()
}

/// A gains section as a config file gives it: the keys it names, over the shipped section for
/// the keys it leaves out (so `[pid] kp = [...]` keeps the shipped `ki` and `kd`).
fn over_shipped<'de, D, T>(deserializer: D, shipped: T) -> Result<T, D::Error>
where
    D: serde::Deserializer<'de>,
    T: Serialize + serde::de::DeserializeOwned,
{
    use serde::de::Error;
    let given = toml::Table::deserialize(deserializer)?;
    let mut merged = toml::Table::try_from(&shipped).map_err(D::Error::custom)?;
    merged.extend(given);
    toml::Value::Table(merged)
        .try_into()
        .map_err(D::Error::custom)
}

fn fsmadrc_over_shipped<'de, D: serde::Deserializer<'de>>(d: D) -> Result<FsmadrcGains, D::Error> {
    over_shipped(d, shipped_fsmadrc())
}

fn smadrc_over_shipped<'de, D: serde::Deserializer<'de>>(d: D) -> Result<SmadrcGains, D::Error> {
    over_shipped(d, shipped_smadrc())
}

fn ladrc_over_shipped<'de, D: serde::Deserializer<'de>>(d: D) -> Result<LadrcGains, D::Error> {
    over_shipped(d, shipped_ladrc())
}

fn pid_over_shipped<'de, D: serde::Deserializer<'de>>(d: D) -> Result<PidGains, D::Error> {
    over_shipped(d, shipped_pid())
}

fn cflc_over_shipped<'de, D: serde::Deserializer<'de>>(d: D) -> Result<CflcGains, D::Error> {
    over_shipped(d, shipped_cflc())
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
    /// `k` in [1, 15], `w_o` in [400, 1200] rad/s on every channel, untuned. The shipped
    /// gains are `tuned.toml`'s section when it has one, these otherwise.
    pub fn paper() -> Self {
        Self::default()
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

impl Default for ControllerConfig {
    fn default() -> Self {
        Self::default_for(ControllerKind::default())
    }
}

impl ControllerConfig {
    /// The shipped config running `kind`.
    pub fn default_for(kind: ControllerKind) -> Self {
        Self {
            kind,
            sample_period_s: DEFAULT_SAMPLE_PERIOD_S,
            b0: DEFAULT_B0,
            b0_mode: InputGainMode::default(),
            nominal_model: None,
            output_limits: None,
            fsmadrc: shipped_fsmadrc(),
            smadrc: shipped_smadrc(),
            ladrc: shipped_ladrc(),
            pid: shipped_pid(),
            cflc: shipped_cflc(),
        }
    }

    /// This config with the untuned (paper) gains of FSMADRC, SMADRC and LADRC in place of the
    /// shipped ones, for comparing the two sets (`auvms run --gains paper`).
    pub fn with_paper_gains(mut self) -> Self {
        self.fsmadrc = FsmadrcGains::paper();
        self.smadrc = SmadrcGains::paper();
        self.ladrc = LadrcGains::paper();
        self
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

        let f = &self.fsmadrc;
        each("fsmadrc.c", &f.c, f64::MIN_POSITIVE, 1e4)?;
        each("fsmadrc.e_max", &f.e_max, f64::MIN_POSITIVE, 1e6)?;
        each("fsmadrc.e_dot_max", &f.e_dot_max, f64::MIN_POSITIVE, 1e6)?;
        theorem_1("fsmadrc.k_min", &f.k_min)?;
        each("fsmadrc.k_max", &f.k_max, 0.0, 1e4)?;
        increasing("fsmadrc.k_min", &f.k_min, "fsmadrc.k_max", &f.k_max)?;
        each("fsmadrc.w_o_min", &f.w_o_min, f64::MIN_POSITIVE, 1e5)?;
        each("fsmadrc.w_o_max", &f.w_o_max, f64::MIN_POSITIVE, 1e5)?;
        increasing("fsmadrc.w_o_min", &f.w_o_min, "fsmadrc.w_o_max", &f.w_o_max)?;

        let s = &self.smadrc;
        each("smadrc.c", &s.c, f64::MIN_POSITIVE, 1e4)?;
        theorem_1("smadrc.k", &s.k)?;
        each("smadrc.w_o", &s.w_o, f64::MIN_POSITIVE, 1e5)?;

        let l = &self.ladrc;
        each("ladrc.w_c", &l.w_c, f64::MIN_POSITIVE, 1e4)?;
        each("ladrc.w_o", &l.w_o, f64::MIN_POSITIVE, 1e5)?;

        let p = &self.pid;
        each("pid.kp", &p.kp, 0.0, 1e9)?;
        each("pid.ki", &p.ki, 0.0, 1e9)?;
        each("pid.kd", &p.kd, 0.0, 1e9)?;
        each("pid.derivative_filter_s", &p.derivative_filter_s, 0.0, 10.0)?;

        let c = &self.cflc;
        each("cflc.e_max", &c.e_max, f64::MIN_POSITIVE, 1e6)?;
        each("cflc.e_dot_max", &c.e_dot_max, f64::MIN_POSITIVE, 1e6)?;
        each("cflc.k_c", &c.k_c, f64::MIN_POSITIVE, 1e9)?;
        each(
            "cflc.derivative_filter_s",
            &c.derivative_filter_s,
            0.0,
            10.0,
        )?;
        Ok(())
    }
}
