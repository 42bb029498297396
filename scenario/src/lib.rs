//! Scenario files: what one run is.
//!
//! The plant reads the initial state, payload events, current, other disturbance and the
//! duration; the controller reads the reference and the actuator limits. Both read the same
//! file, so a scenario is data, not code (`scenarios/task1.toml`, `scenarios/task2.toml`).
//!
//! Units: SI throughout (m, rad, s, kg, N, N m) unless a key's name says otherwise
//! (`heading_deg`). Channel order is `q = [x, y, z, phi, theta, psi, th1, th2, th3]`.

use serde::{Deserialize, Serialize};

use auvms_actuation::Actuation;
use auvms_config::{check_count, check_positive, check_range, ConfigError};

pub mod random;

pub use auvms_reference::{ChannelTrajectory, CHANNELS};

/// One run: where it starts, what to follow, what happens to the vehicle on the way.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name used in reports (`task1`).
    pub name: String,
    /// One line for humans.
    #[serde(default)]
    pub description: String,
    /// Length of the run, s. Allowed: (0, 86400].
    pub duration_s: f64,
    /// Seed of the current's, the disturbance's and the sensors' random processes, each on
    /// its own stream ([`random::stream`]).
    #[serde(default)]
    pub seed: u64,
    pub initial: InitialState,
    /// Reference trajectory per channel, nine entries in channel order.
    pub reference: [ChannelTrajectory; CHANNELS],
    /// Payloads picked up and dropped off at the end effector.
    #[serde(default)]
    pub payload: Vec<PayloadEvent>,
    #[serde(default)]
    pub current: CurrentSpec,
    #[serde(default)]
    pub disturbance: DisturbanceSpec,
    /// Changes of the sea water's density during the run (a halocline or thermocline crossed,
    /// the paper's "density change" disturbance): each ramps linearly from the density before
    /// it to its own over its duration. Empty: the model file's density throughout.
    #[serde(default)]
    pub density_changes: Vec<DensityChange>,
    /// Actuator limit per channel in q-coordinates, |u_i| <= limit_i (N for x, y, z; N m for
    /// the angles and joints). Allowed: each in (0, 1e6].
    pub actuator_limits: [f64; CHANNELS],
    /// What the plant's sensors make of the true state; perfect sensing (the controller sees
    /// the true `q`, `q'` every tick) when omitted, as in the paper's tasks.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensors: Option<SensorSpec>,
    /// The vehicle's actuators (`[actuation]`); the ideal actuator when omitted, as in the
    /// paper's tasks: the plant applies the generalized force commanded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub actuation: Option<ActuationSpec>,
}

/// The vehicle the plant's thrusters and joint drives are (`[actuation]`), and what fails on
/// the way (docs/actuation.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuationSpec {
    /// `"ideal"` (the generalized force applied exactly, the next tick), a preset name of
    /// [`auvms_actuation::PRESETS`], or a vehicle actuation file's path. Default `"ideal"`.
    #[serde(default = "ideal")]
    pub vehicle: String,
    /// Thrusters derated or failed during the run, applied by the plant.
    #[serde(default)]
    pub failures: Vec<ThrusterFailure>,
}

/// The vehicle name of the ideal actuator.
pub const IDEAL_VEHICLE: &str = "ideal";

fn ideal() -> String {
    IDEAL_VEHICLE.to_owned()
}

/// From `at_s` on, thruster `thruster` delivers `efficiency` of its thrust (0: failed).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThrusterFailure {
    /// Index into the vehicle's `[[thrusters]]`. Allowed: below the vehicle's count.
    pub thruster: usize,
    /// Run time, s. Allowed: [0, duration_s].
    pub at_s: f64,
    /// Allowed: [0, 1].
    pub efficiency: f64,
    /// Whether the allocator is told at `at_s` (it then allocates around the thruster) or the
    /// controller is left to find out from the motion.
    pub known_to_allocator: bool,
}

impl ActuationSpec {
    /// The vehicle, `None` for the ideal actuator; every failure checked against it.
    pub fn vehicle(&self, duration_s: f64) -> Result<Option<Actuation>, ConfigError> {
        if self.vehicle == IDEAL_VEHICLE {
            if !self.failures.is_empty() {
                return Err(ConfigError::invalid(
                    "actuation.failures",
                    format!("{} failures", self.failures.len()),
                    "allowed: none with vehicle = \"ideal\" (it has no thrusters)",
                ));
            }
            return Ok(None);
        }
        let vehicle = Actuation::load(&self.vehicle).map_err(|e| match e {
            ConfigError::Read { .. } => ConfigError::invalid(
                "actuation.vehicle",
                format!("{:?}", self.vehicle),
                format!(
                    "\"ideal\", a preset ({}) or an existing vehicle actuation file",
                    auvms_actuation::PRESETS
                        .iter()
                        .map(|(name, _)| *name)
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ),
            other => other,
        })?;
        let count = vehicle.thrusters.len();
        for (i, f) in self.failures.iter().enumerate() {
            let key = |k: &str| format!("actuation.failures[{i}].{k}");
            if f.thruster >= count {
                return Err(ConfigError::invalid(
                    key("thruster"),
                    f.thruster,
                    format!(
                        "allowed: a thruster index 0..={} of {}",
                        count - 1,
                        self.vehicle
                    ),
                ));
            }
            check_range(&key("at_s"), f.at_s, 0.0, duration_s)?;
            check_range(&key("efficiency"), f.efficiency, 0.0, 1.0)?;
        }
        Ok(Some(vehicle))
    }
}

/// Largest `latency_ticks`: the plant's delay line is sized from it at start-up.
pub const MAX_LATENCY_TICKS: u32 = 1000;
/// Largest `rate_hz`; a rate at or above the loop's measures every tick.
pub const MAX_SENSOR_RATE_HZ: f64 = 1e4;

/// The sensor suite (`[sensors]`): per channel, nine entries in channel order
/// `q = [x, y, z, phi, theta, psi, th1, th2, th3]`. Each array defaults to zeros (ideal), so a
/// file lists only what its sensors do. The plant applies it where it builds the state message
/// (`auvms-sensors`), seeded from the scenario's `seed`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// White noise on each measured `q_i`, standard deviation (m, rad). Allowed: [0, 10].
    #[serde(default)]
    pub noise_std: [f64; CHANNELS],
    /// Bias random walk on each `q_i`: the bias's standard deviation grows by this per
    /// sqrt(s) (m/sqrt(s), rad/sqrt(s)). Allowed: [0, 1].
    #[serde(default)]
    pub bias_walk_std: [f64; CHANNELS],
    /// Quantization step of each `q_i` (an encoder's resolution, m or rad); 0 = none.
    /// Allowed: [0, 1].
    #[serde(default)]
    pub quantization: [f64; CHANNELS],
    /// How often each `q_i` is measured, Hz; between samples the last value is held. 0 or at
    /// least the loop rate = every tick; otherwise every `round(loop rate / rate_hz)` ticks.
    /// Allowed: [0, 1e4].
    #[serde(default)]
    pub rate_hz: [f64; CHANNELS],
    /// How old each measurement is when published, in loop ticks. Allowed: 0..=1000.
    #[serde(default)]
    pub latency_ticks: [u32; CHANNELS],
    /// White noise on each measured rate `q'_i`, standard deviation (m/s, rad/s).
    /// Allowed: [0, 100].
    #[serde(default)]
    pub rate_noise_std: [f64; CHANNELS],
    /// Whether the state carries measured rates; when false `qd` is zero, the state says so
    /// (`StateFlags::RATES_NOT_MEASURED`), and the controllers estimate the rates.
    #[serde(default = "default_true")]
    pub rates_measured: bool,
    /// Intervals during which a channel is not updated (its last value is held).
    #[serde(default)]
    pub dropouts: Vec<Dropout>,
}

fn default_true() -> bool {
    true
}

impl Default for SensorSpec {
    /// Ideal sensors: no noise, no bias, no quantization, every tick, no latency, rates
    /// measured.
    fn default() -> Self {
        Self {
            noise_std: [0.0; CHANNELS],
            bias_walk_std: [0.0; CHANNELS],
            quantization: [0.0; CHANNELS],
            rate_hz: [0.0; CHANNELS],
            latency_ticks: [0; CHANNELS],
            rate_noise_std: [0.0; CHANNELS],
            rates_measured: true,
            dropouts: Vec::new(),
        }
    }
}

/// Channel `channel` is not updated from `start_s` for `duration_s` (run time, s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Dropout {
    /// Allowed: 0..=8.
    pub channel: usize,
    /// Allowed: [0, 86400].
    pub start_s: f64,
    /// Allowed: [0, 86400].
    pub duration_s: f64,
}

impl SensorSpec {
    /// Checks every value against its allowed range; keys are named `sensors.noise_std[3]`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for i in 0..CHANNELS {
            let key = |k: &str| format!("sensors.{k}[{i}]");
            check_range(&key("noise_std"), self.noise_std[i], 0.0, 10.0)?;
            check_range(&key("bias_walk_std"), self.bias_walk_std[i], 0.0, 1.0)?;
            check_range(&key("quantization"), self.quantization[i], 0.0, 1.0)?;
            check_range(&key("rate_hz"), self.rate_hz[i], 0.0, MAX_SENSOR_RATE_HZ)?;
            check_count(
                &key("latency_ticks"),
                self.latency_ticks[i] as usize,
                0,
                MAX_LATENCY_TICKS as usize,
            )?;
            check_range(&key("rate_noise_std"), self.rate_noise_std[i], 0.0, 100.0)?;
        }
        for (i, d) in self.dropouts.iter().enumerate() {
            let key = |k: &str| format!("sensors.dropouts[{i}].{k}");
            if d.channel >= CHANNELS {
                return Err(ConfigError::invalid(
                    key("channel"),
                    d.channel,
                    "allowed: a channel index 0..=8",
                ));
            }
            check_range(&key("start_s"), d.start_s, 0.0, 86_400.0)?;
            check_range(&key("duration_s"), d.duration_s, 0.0, 86_400.0)?;
        }
        Ok(())
    }

    /// The longest latency over the channels, ticks.
    pub fn max_latency_ticks(&self) -> u32 {
        self.latency_ticks.iter().copied().max().unwrap_or(0)
    }
}

/// Initial generalized coordinates and rates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialState {
    /// `q(0)`: m and rad.
    pub q: [f64; CHANNELS],
    /// `q'(0)`: m/s and rad/s; zero when omitted.
    #[serde(default)]
    pub qd: [f64; CHANNELS],
}

/// A payload rigidly attached at the end effector between `attach_s` and `detach_s`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadEvent {
    /// Allowed: (0, 1000] kg.
    pub mass_kg: f64,
    /// Allowed: [100, 50000] kg/m^3; its volume sets its buoyancy.
    pub density_kg_m3: f64,
    /// Run time of pick-up, s.
    pub attach_s: f64,
    /// Run time of drop-off, s; kept to the end of the run when omitted.
    #[serde(default)]
    pub detach_s: Option<f64>,
}

/// One change of the water's density: from `start_s` on, linearly over `duration_s`, to
/// `density_kg_m3`. Changes must not overlap.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DensityChange {
    /// Allowed: [0, duration_s].
    pub start_s: f64,
    /// Allowed: [0, 3600]; 0 is a step.
    pub duration_s: f64,
    /// The density after the change, kg/m^3. Allowed: [900, 1100] (fresh to very salty water).
    pub density_kg_m3: f64,
}

/// The water's density at `time_s` when it starts at `initial_kg_m3`: piecewise linear
/// through `changes` (a scenario's `density_changes`).
pub fn density_at(changes: &[DensityChange], initial_kg_m3: f64, time_s: f64) -> f64 {
    let mut density = initial_kg_m3;
    for change in changes {
        if time_s <= change.start_s {
            break;
        }
        let progress = if change.duration_s > 0.0 {
            ((time_s - change.start_s) / change.duration_s).min(1.0)
        } else {
            1.0
        };
        density += progress * (change.density_kg_m3 - density);
    }
    density
}

/// The ocean current: speed and direction, each a bounded first-order Gauss-Markov process
/// (paper eq. 5) about its mean, or constant when `gauss_markov` is off.
///
/// The current's earth-frame (NED) velocity is
/// `V [cos(el) cos(hd), cos(el) sin(hd), sin(el)]` with `hd` the heading (the direction the water
/// flows towards, clockwise from north = x) and `el` the elevation (positive downwards).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurrentSpec {
    /// Mean speed, m/s. Allowed: [0, 5].
    #[serde(default)]
    pub speed_m_s: f64,
    /// Mean heading, degrees clockwise from north.
    #[serde(default)]
    pub heading_deg: f64,
    /// Mean elevation, degrees, positive down. Allowed: [-90, 90].
    #[serde(default)]
    pub elevation_deg: f64,
    /// Random variation about the means; off when omitted.
    #[serde(default)]
    pub gauss_markov: Option<CurrentGaussMarkov>,
}

impl Default for CurrentSpec {
    fn default() -> Self {
        Self {
            speed_m_s: 0.0,
            heading_deg: 0.0,
            elevation_deg: 0.0,
            gauss_markov: None,
        }
    }
}

/// Parameters of the three Gauss-Markov states of the current.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurrentGaussMarkov {
    pub speed: GaussMarkov,
    pub heading: GaussMarkov,
    pub elevation: GaussMarkov,
    /// Time constant of the first-order lag through which the random current reaches the
    /// bodies, s. Eq. (5)'s Gauss-Markov process has no derivative: its increments over one
    /// period `h` would give the water an acceleration of white noise with standard deviation
    /// `sigma sqrt(2 mu / h)` (0.7 m/s^2 for Task I's speed at 1 ms, a force of about 75 N
    /// rms on the hull every tick), an artefact of the discretisation, not of the sea. The lag
    /// leaves variations slower than it (the process's own correlation time is `1 / mu`)
    /// alone. 0: none (eq. 5 as printed). Allowed: [0, 100]. Default 0.5.
    #[serde(default = "default_current_smoothing_s")]
    pub smoothing_s: f64,
}

fn default_current_smoothing_s() -> f64 {
    0.5
}

/// `x' = -mu (x - m) + w`, discretised exactly:
/// `x <- m + exp(-mu h)(x - m) + sigma sqrt(1 - exp(-2 mu h)) N(0, 1)`, then clamped to
/// `[m - bound, m + bound]`. `sigma` is the stationary standard deviation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaussMarkov {
    /// Inverse correlation time, 1/s. Allowed: (0, 1000].
    pub mu_per_s: f64,
    /// Stationary standard deviation, in the state's unit (m/s or degrees). Allowed: [0, 1e3].
    pub sigma: f64,
    /// Largest departure from the mean, same unit. Allowed: [0, 1e3].
    pub bound: f64,
}

/// Other disturbance `tau_o` (paper eq. 9), generalized forces in q-coordinates added to the
/// input. Off by default.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DisturbanceSpec {
    #[serde(default)]
    pub sinusoids: Vec<Sinusoid>,
    #[serde(default)]
    pub noise: Option<BandLimitedNoise>,
}

/// `amplitude * sin(2 pi frequency_hz t + phase_rad)` on one channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sinusoid {
    /// Allowed: 0..=8.
    pub channel: usize,
    /// N or N m.
    pub amplitude: f64,
    /// Allowed: [0, 500] Hz.
    pub frequency_hz: f64,
    #[serde(default)]
    pub phase_rad: f64,
}

/// White noise through a first-order low-pass at `bandwidth_hz`, per channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BandLimitedNoise {
    /// Stationary standard deviation per channel, N or N m. Allowed: each in [0, 1e4].
    pub std: [f64; CHANNELS],
    /// Allowed: (0, 500] Hz.
    pub bandwidth_hz: f64,
}

impl Scenario {
    /// Checks every value against its allowed range; the error names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_positive("duration_s", self.duration_s, 86_400.0)?;
        for i in 0..CHANNELS {
            check_range(&format!("initial.q[{i}]"), self.initial.q[i], -1e6, 1e6)?;
            check_range(&format!("initial.qd[{i}]"), self.initial.qd[i], -1e3, 1e3)?;
            check_positive(
                &format!("actuator_limits[{i}]"),
                self.actuator_limits[i],
                1e6,
            )?;
        }
        for (i, trajectory) in self.reference.iter().enumerate() {
            trajectory.validate(&format!("reference[{i}]"))?;
        }
        for (i, p) in self.payload.iter().enumerate() {
            let key = |k: &str| format!("payload[{i}].{k}");
            check_positive(&key("mass_kg"), p.mass_kg, 1000.0)?;
            check_range(&key("density_kg_m3"), p.density_kg_m3, 100.0, 50_000.0)?;
            check_range(&key("attach_s"), p.attach_s, 0.0, self.duration_s)?;
            if let Some(detach) = p.detach_s {
                check_range(&key("detach_s"), detach, p.attach_s, f64::MAX)?;
            }
        }
        let mut previous_end_s = 0.0;
        for (i, d) in self.density_changes.iter().enumerate() {
            let key = |k: &str| format!("density_changes[{i}].{k}");
            check_range(&key("start_s"), d.start_s, previous_end_s, self.duration_s)?;
            check_range(&key("duration_s"), d.duration_s, 0.0, 3600.0)?;
            check_range(&key("density_kg_m3"), d.density_kg_m3, 900.0, 1100.0)?;
            previous_end_s = d.start_s + d.duration_s;
        }
        let c = &self.current;
        check_range("current.speed_m_s", c.speed_m_s, 0.0, 5.0)?;
        check_range("current.heading_deg", c.heading_deg, -360.0, 360.0)?;
        check_range("current.elevation_deg", c.elevation_deg, -90.0, 90.0)?;
        if let Some(gm) = &c.gauss_markov {
            check_range(
                "current.gauss_markov.smoothing_s",
                gm.smoothing_s,
                0.0,
                100.0,
            )?;
            for (name, g) in [
                ("speed", &gm.speed),
                ("heading", &gm.heading),
                ("elevation", &gm.elevation),
            ] {
                let key = |k: &str| format!("current.gauss_markov.{name}.{k}");
                check_positive(&key("mu_per_s"), g.mu_per_s, 1000.0)?;
                check_range(&key("sigma"), g.sigma, 0.0, 1e3)?;
                check_range(&key("bound"), g.bound, 0.0, 1e3)?;
            }
        }
        for (i, s) in self.disturbance.sinusoids.iter().enumerate() {
            let key = |k: &str| format!("disturbance.sinusoids[{i}].{k}");
            if s.channel >= CHANNELS {
                return Err(ConfigError::invalid(
                    key("channel"),
                    s.channel,
                    "allowed: a channel index 0..=8",
                ));
            }
            check_range(&key("amplitude"), s.amplitude, -1e6, 1e6)?;
            check_range(&key("frequency_hz"), s.frequency_hz, 0.0, 500.0)?;
            check_range(&key("phase_rad"), s.phase_rad, -1e3, 1e3)?;
        }
        if let Some(n) = &self.disturbance.noise {
            for i in 0..CHANNELS {
                check_range(&format!("disturbance.noise.std[{i}]"), n.std[i], 0.0, 1e4)?;
            }
            check_positive("disturbance.noise.bandwidth_hz", n.bandwidth_hz, 500.0)?;
        }
        if let Some(sensors) = &self.sensors {
            sensors.validate()?;
        }
        self.vehicle()?;
        Ok(())
    }

    /// The scenario's vehicle (`[actuation]`), `None` for the ideal actuator.
    pub fn vehicle(&self) -> Result<Option<Actuation>, ConfigError> {
        match &self.actuation {
            None => Ok(None),
            Some(spec) => spec.vehicle(self.duration_s),
        }
    }
}

/// The scenarios that ship with the project, embedded so that every binary can run them
/// without a file.
pub mod builtin {
    /// Paper Task I (`scenarios/task1.toml`).
    pub const TASK1_TOML: &str = include_str!("../../scenarios/task1.toml");
    /// Paper Task II (`scenarios/task2.toml`).
    pub const TASK2_TOML: &str = include_str!("../../scenarios/task2.toml");
    /// Task I with the sensor suite of a small AUVMS (`scenarios/task1_sensors.toml`).
    pub const TASK1_SENSORS_TOML: &str = include_str!("../../scenarios/task1_sensors.toml");
    /// Task II with the same sensor suite (`scenarios/task2_sensors.toml`).
    pub const TASK2_SENSORS_TOML: &str = include_str!("../../scenarios/task2_sensors.toml");

    /// The training scenario the shipped gains are tuned on besides the two tasks
    /// (`scenarios/family.toml`).
    pub const FAMILY_TOML: &str = include_str!("../../scenarios/family.toml");
    /// The held-out scenario no gains were tuned on (`scenarios/holdout.toml`).
    pub const HOLDOUT_TOML: &str = include_str!("../../scenarios/holdout.toml");

    /// The names of the embedded scenarios.
    pub const NAMES: [&str; 6] = [
        "task1",
        "task2",
        "task1_sensors",
        "task2_sensors",
        "family",
        "holdout",
    ];

    /// The embedded scenario called `name`, as TOML text.
    pub fn toml(name: &str) -> Option<&'static str> {
        match name {
            "task1" => Some(TASK1_TOML),
            "task2" => Some(TASK2_TOML),
            "task1_sensors" => Some(TASK1_SENSORS_TOML),
            "task2_sensors" => Some(TASK2_SENSORS_TOML),
            "family" => Some(FAMILY_TOML),
            "holdout" => Some(HOLDOUT_TOML),
            _ => None,
        }
    }
}

impl Scenario {
    /// The digest plant and controller compare to tell that they run the same scenario
    /// ([`auvms_config::digest`] of every key, as read).
    pub fn digest(&self) -> Result<u64, ConfigError> {
        auvms_config::digest(self, std::path::Path::new(&self.name))
    }
}

/// Reads a scenario: a name of [`builtin::NAMES`] is an embedded one, anything else a file
/// path. A name that is neither is refused as key `scenario`, with the file the name came
/// from left for the caller to fill in ([`ConfigError::in_file`]).
pub fn load_scenario(name_or_path: &str) -> Result<Scenario, ConfigError> {
    let path = std::path::Path::new(name_or_path);
    let scenario: Scenario = match builtin::toml(name_or_path) {
        Some(text) => auvms_config::parse_toml(text, path)?,
        None if !path.exists() => {
            return Err(ConfigError::invalid(
                "scenario",
                format!("{name_or_path:?}"),
                format!(
                    "neither a built-in scenario ({}) nor an existing file",
                    builtin::NAMES.join(", ")
                ),
            ))
        }
        None => auvms_config::load_toml(path)?,
    };
    scenario.validate().map_err(|e| e.in_file(path))?;
    Ok(scenario)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_density_ramps_from_one_change_to_the_next_and_holds_between() {
        let changes = [
            DensityChange {
                start_s: 2.0,
                duration_s: 2.0,
                density_kg_m3: 1029.0,
            },
            DensityChange {
                start_s: 6.0,
                duration_s: 0.0,
                density_kg_m3: 1021.0,
            },
        ];
        let at = |t| density_at(&changes, 1025.0, t);
        assert_eq!(at(1.0), 1025.0);
        assert_eq!(at(3.0), 1027.0);
        assert_eq!(at(5.0), 1029.0);
        assert_eq!(at(6.5), 1021.0);
    }
}
