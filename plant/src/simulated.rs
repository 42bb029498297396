//! The coupled 9-DOF simulator (`plant_sim`) behind the [`Plant`] seam.
//!
//! [`plant_sim::Simulator`] knows its period but not the run's length, and steps with the
//! command as an argument; this adapter adds the run length (from the scenario) and holds the
//! command written last, so that the serve loop sees the simulator as it would a hardware
//! bridge.

use auvms_scenario::Scenario;
use ipc_types::{CHANNELS, MAX_THRUSTERS};
use plant_sim::params::ModelParams;
use plant_sim::{PlantSnapshot, SimError, Simulator};

use crate::plant::{first_non_finite, Plant, PlantError, PlantReading};

/// Simulated time in whole ns, as the state message carries it.
fn time_ns(time_s: f64) -> u64 {
    (time_s * 1e9).round() as u64
}

impl From<PlantSnapshot> for PlantReading {
    fn from(s: PlantSnapshot) -> Self {
        Self {
            time_ns: time_ns(s.time_s),
            q: s.q,
            qd: s.qd,
            qdd_true: s.qdd_true,
            disturbance_true: s.disturbance_true,
            u_applied: s.u_applied,
            payload_attached: s.payload_attached,
            fault_injected: false,
        }
    }
}

/// The simulator over one scenario, with the command it holds.
#[derive(Debug, Clone)]
pub struct SimulatedPlant {
    sim: Simulator,
    period_ns: u64,
    periods: u64,
    advances: u64,
    held: [f64; CHANNELS],
    held_thrusters: [f64; MAX_THRUSTERS],
}

impl SimulatedPlant {
    /// The simulator of `model` over `scenario`, at rest in the scenario's initial state.
    pub fn new(model: &ModelParams, scenario: &Scenario) -> Result<Self, SimError> {
        let sim = Simulator::new(model, scenario)?;
        Ok(Self {
            period_ns: time_ns(sim.period_s()),
            periods: (scenario.duration_s / sim.period_s()).round() as u64,
            sim,
            advances: 0,
            held: [0.0; CHANNELS],
            held_thrusters: [0.0; MAX_THRUSTERS],
        })
    }

    /// The simulator itself, for what only a simulation has (energy, momentum, the current).
    pub fn simulator(&self) -> &Simulator {
        &self.sim
    }
}

impl Plant for SimulatedPlant {
    fn period_ns(&self) -> u64 {
        self.period_ns
    }

    fn run_periods(&self) -> Option<u64> {
        Some(self.periods)
    }

    fn read(&mut self) -> Result<PlantReading, PlantError> {
        Ok(self.sim.snapshot().into())
    }

    fn write(&mut self, u: &[f64; CHANNELS]) -> Result<(), PlantError> {
        if let Some(channel) = first_non_finite(u) {
            return Err(PlantError::NonFiniteCommand { channel });
        }
        self.held = *u;
        Ok(())
    }

    fn write_thrusters(&mut self, commands: &[f64; MAX_THRUSTERS]) -> Result<(), PlantError> {
        if let Some(channel) = commands.iter().position(|c| !c.is_finite()) {
            return Err(PlantError::NonFiniteCommand { channel });
        }
        self.held_thrusters = *commands;
        Ok(())
    }

    fn advance(&mut self) -> Result<(), PlantError> {
        if self.advances >= self.periods {
            return Err(PlantError::RunEnded {
                periods: self.periods,
            });
        }
        self.sim
            .step_with_thrusters(&self.held, &self.held_thrusters);
        self.advances += 1;
        Ok(())
    }
}
