//! Offline open-loop runs (`auvms-plant simulate`): constant generalized forces, a constant
//! current, an optional payload held from t = 0, written as CSV.

use std::io::Write;

use crate::params::ModelParams;
use auvms_scenario::{
    ChannelTrajectory, CurrentSpec, DisturbanceSpec, InitialState, PayloadEvent, Scenario,
};

use auvms_config::{check_range, ConfigError};

use crate::dynamics::DOF;
use crate::simulator::{PlantSnapshot, SimError, Simulator};

/// Density of a payload given only by its mass: aluminium, as the paper's Task I.
pub const DEFAULT_PAYLOAD_DENSITY_KG_M3: f64 = 2700.0;
/// Actuator limit of open-loop runs: the largest a scenario allows, so `tau` is not clamped
/// in practice.
const OPEN_LOOP_LIMIT: f64 = 1e6;

/// One open-loop run.
#[derive(Debug, Clone, PartialEq)]
pub struct OpenLoopRun {
    pub duration_s: f64,
    /// Constant generalized force per channel, q-coordinates, N and N m.
    pub tau: [f64; DOF],
    pub current_speed_m_s: f64,
    /// Direction the water flows towards, degrees clockwise from north.
    pub current_heading_deg: f64,
    /// Payload held at the end effector from t = 0, kg.
    pub payload_mass_kg: Option<f64>,
    pub q0: [f64; DOF],
}

impl Default for OpenLoopRun {
    fn default() -> Self {
        Self {
            duration_s: 10.0,
            tau: [0.0; DOF],
            current_speed_m_s: 0.0,
            current_heading_deg: 0.0,
            payload_mass_kg: None,
            q0: [0.0; DOF],
        }
    }
}

impl OpenLoopRun {
    /// Checks the run's settings, naming them as `auvms-plant simulate`'s flags.
    pub fn validate(&self) -> Result<(), InvalidArgument> {
        self.check().map_err(|e| match e {
            ConfigError::Invalid {
                key,
                value,
                allowed,
                ..
            } => InvalidArgument {
                flag: key,
                value,
                allowed,
            },
            other => InvalidArgument {
                flag: String::new(),
                value: String::new(),
                allowed: other.to_string(),
            },
        })
    }

    fn check(&self) -> Result<(), ConfigError> {
        let positive = |key: &str, v: f64, max: f64| {
            if v.is_finite() && v > 0.0 && v <= max {
                Ok(())
            } else {
                Err(ConfigError::invalid(
                    key,
                    v,
                    format!("allowed: a finite number in (0, {max}]"),
                ))
            }
        };
        positive("--duration", self.duration_s, 86_400.0)?;
        check_range("--current-speed", self.current_speed_m_s, 0.0, 5.0)?;
        check_range("--current-heading", self.current_heading_deg, -360.0, 360.0)?;
        if let Some(m) = self.payload_mass_kg {
            positive("--payload-mass", m, 1000.0)?;
        }
        for (i, t) in self.tau.iter().enumerate() {
            check_range(&format!("--tau {i}"), *t, -OPEN_LOOP_LIMIT, OPEN_LOOP_LIMIT)?;
        }
        Ok(())
    }

    /// The run as a scenario (Gauss-Markov off, no other disturbance).
    pub fn scenario(&self) -> Scenario {
        Scenario {
            name: "open-loop".into(),
            description: "auvms-plant simulate".into(),
            duration_s: self.duration_s,
            seed: 0,
            initial: InitialState {
                q: self.q0,
                qd: [0.0; DOF],
            },
            reference: std::array::from_fn(|i| ChannelTrajectory::Constant { value: self.q0[i] }),
            payload: self
                .payload_mass_kg
                .map(|mass_kg| PayloadEvent {
                    mass_kg,
                    density_kg_m3: DEFAULT_PAYLOAD_DENSITY_KG_M3,
                    attach_s: 0.0,
                    detach_s: None,
                })
                .into_iter()
                .collect(),
            current: CurrentSpec {
                speed_m_s: self.current_speed_m_s,
                heading_deg: self.current_heading_deg,
                elevation_deg: 0.0,
                gauss_markov: None,
            },
            disturbance: DisturbanceSpec::default(),
            density_changes: Vec::new(),
            actuator_limits: [OPEN_LOOP_LIMIT; DOF],
            sensors: None,
            actuation: None,
        }
    }

    /// Runs it, handing every snapshot (the initial one included, then one per period) to
    /// `each`.
    pub fn run(
        &self,
        model: &ModelParams,
        mut each: impl FnMut(&PlantSnapshot),
    ) -> Result<(), SimError> {
        let mut sim = Simulator::new(model, &self.scenario())?;
        let steps = (self.duration_s / sim.period_s()).round() as u64;
        each(&sim.snapshot());
        for _ in 0..steps {
            sim.step(&self.tau);
            each(&sim.snapshot());
        }
        Ok(())
    }
}

/// An open-loop setting out of range.
#[derive(Debug, thiserror::Error)]
#[error("{flag} = {value}: {allowed}")]
pub struct InvalidArgument {
    pub flag: String,
    pub value: String,
    pub allowed: String,
}

/// Why an open-loop run could not be written.
#[derive(Debug, thiserror::Error)]
pub enum SimulateError {
    #[error(transparent)]
    Arguments(#[from] InvalidArgument),
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error("cannot write the CSV: {0}")]
    Write(#[from] std::io::Error),
}

/// The CSV header, `t,q0..q8,qd0..qd8`.
pub fn csv_header() -> String {
    let mut h = String::from("t");
    for i in 0..DOF {
        h.push_str(&format!(",q{i}"));
    }
    for i in 0..DOF {
        h.push_str(&format!(",qd{i}"));
    }
    h
}

/// Runs `run` and writes one CSV row per period (shortest round-trip decimal form, so the
/// file reproduces the library's numbers exactly).
pub fn write_csv(
    run: &OpenLoopRun,
    model: &ModelParams,
    out: &mut impl Write,
) -> Result<(), SimulateError> {
    run.validate()?;
    writeln!(out, "{}", csv_header())?;
    let mut io_error = None;
    run.run(model, |s| {
        if io_error.is_some() {
            return;
        }
        let mut line = format!("{}", s.time_s);
        for v in s.q.iter().chain(s.qd.iter()) {
            line.push_str(&format!(",{v}"));
        }
        if let Err(e) = writeln!(out, "{line}") {
            io_error = Some(e);
        }
    })?;
    match io_error {
        Some(e) => Err(e.into()),
        None => Ok(()),
    }
}
