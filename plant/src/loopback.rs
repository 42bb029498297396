//! A loopback "hardware" stub: nine decoupled double integrators behind the same [`Plant`] seam
//! as the simulator (`auvms-plant serve --plant loopback`), so that a controller, the IPC and
//! the serve loop can be staged without the physics, as ros2_control's mock hardware is.
//!
//! Each channel is the model the ADRC laws are designed for (eq. 23), with no coupling:
//!
//! ```text
//! y_i'' = b_i u_i + d_i        b_i = LOOPBACK_INPUT_GAIN[i], d_i = LOOPBACK_LOAD[i]
//! ```
//!
//! `u_i` is clamped to the scenario's actuator limits and held over each period (zero-order
//! hold); with `u` and `d` constant over the period `h` the integration is exact:
//! `y <- y + h y' + h^2/2 y''`, `y' <- y' + h y''`. The stub starts at the scenario's initial
//! state and runs for its duration; it carries no payload and feels no current.

use auvms_scenario::Scenario;
use ipc_types::CHANNELS;

use crate::plant::{first_non_finite, Plant, PlantError, PlantReading};

/// The stub's period, ns: the loops' 1 kHz (docs/timing.md).
pub const LOOPBACK_PERIOD_NS: u64 = 1_000_000;

/// Input gain `b_i` per channel: 1/kg for x, y, z, 1/(kg m^2) for the angles and joints.
///
/// The default model's `(M^-1)_ii` at Task I's initial configuration, as
/// `auvms-plant b0 --q0 0.012,-4.71,-2.885,0,0,0,1.0472,0.5236,0.3491` prints them (the
/// controller's shipped `b0`): the default controller meets the gain it was tuned for, so a
/// tracking error on this stub is the controller's or the loop's, not a model mismatch.
/// `the_loopback_gains_are_the_default_models_at_the_task1_start` keeps them in step.
pub const LOOPBACK_INPUT_GAIN: [f64; CHANNELS] = [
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

/// Constant load `d_i` per channel, in the units of `q''` (m/s^2, rad/s^2): what a net
/// buoyancy or a steady current would add, small beside the actuators (0.05 m/s^2 in heave
/// is 4 N on the 78 kg system). Nonzero so that an observer has something to find; alternating
/// signs so that a sign error on one channel shows.
pub const LOOPBACK_LOAD: [f64; CHANNELS] =
    [0.05, -0.05, 0.05, 0.02, -0.02, 0.02, 0.05, -0.05, 0.05];

/// The stub over one scenario.
#[derive(Debug, Clone)]
pub struct LoopbackPlant {
    limits: [f64; CHANNELS],
    periods: u64,
    advances: u64,
    held: [f64; CHANNELS],
    reading: PlantReading,
}

impl LoopbackPlant {
    /// At rest in `scenario`'s initial state (its `qd` included), for its duration.
    pub fn new(scenario: &Scenario) -> Self {
        let h_s = LOOPBACK_PERIOD_NS as f64 * 1e-9;
        Self {
            limits: scenario.actuator_limits,
            periods: (scenario.duration_s / h_s).round() as u64,
            advances: 0,
            held: [0.0; CHANNELS],
            reading: PlantReading {
                time_ns: 0,
                q: scenario.initial.q,
                qd: scenario.initial.qd,
                qdd_true: LOOPBACK_LOAD,
                disturbance_true: LOOPBACK_LOAD,
                u_applied: [0.0; CHANNELS],
                payload_attached: false,
                fault_injected: false,
            },
        }
    }
}

impl Plant for LoopbackPlant {
    fn period_ns(&self) -> u64 {
        LOOPBACK_PERIOD_NS
    }

    fn run_periods(&self) -> Option<u64> {
        Some(self.periods)
    }

    fn read(&mut self) -> Result<PlantReading, PlantError> {
        Ok(self.reading)
    }

    fn write(&mut self, u: &[f64; CHANNELS]) -> Result<(), PlantError> {
        if let Some(channel) = first_non_finite(u) {
            return Err(PlantError::NonFiniteCommand { channel });
        }
        self.held = *u;
        Ok(())
    }

    fn advance(&mut self) -> Result<(), PlantError> {
        if self.advances >= self.periods {
            return Err(PlantError::RunEnded {
                periods: self.periods,
            });
        }
        let h = LOOPBACK_PERIOD_NS as f64 * 1e-9;
        let r = &mut self.reading;
        for i in 0..CHANNELS {
            let u = self.held[i].clamp(-self.limits[i], self.limits[i]);
            let acceleration = LOOPBACK_INPUT_GAIN[i] * u + LOOPBACK_LOAD[i];
            r.q[i] += h * r.qd[i] + 0.5 * h * h * acceleration;
            r.qd[i] += h * acceleration;
            r.qdd_true[i] = acceleration;
            // xi_i = q_i'' - b0_i u_i with the stub's own gain: exactly the load.
            r.disturbance_true[i] = LOOPBACK_LOAD[i];
            r.u_applied[i] = u;
        }
        self.advances += 1;
        r.time_ns = self.advances * LOOPBACK_PERIOD_NS;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const H_S: f64 = LOOPBACK_PERIOD_NS as f64 * 1e-9;
    const PERIODS: u64 = 1_000;

    fn task1() -> Scenario {
        auvms_scenario::load_scenario("task1").unwrap()
    }

    #[test]
    fn a_constant_force_gives_the_closed_form_parabola() {
        let scenario = task1();
        let mut plant = LoopbackPlant::new(&scenario);
        let u = [10.0; CHANNELS];
        plant.write(&u).unwrap();
        for _ in 0..PERIODS {
            plant.advance().unwrap();
        }
        let reading = plant.read().unwrap();
        let t = PERIODS as f64 * H_S;
        let (q0, qd0) = (scenario.initial.q, scenario.initial.qd);
        for i in 0..CHANNELS {
            let a = LOOPBACK_INPUT_GAIN[i] * u[i] + LOOPBACK_LOAD[i];
            let q = q0[i] + qd0[i] * t + 0.5 * a * t * t;
            let qd = qd0[i] + a * t;
            assert!((reading.q[i] - q).abs() <= 1e-9 * (1.0 + q.abs()), "q[{i}]");
            assert!(
                (reading.qd[i] - qd).abs() <= 1e-9 * (1.0 + qd.abs()),
                "qd[{i}]"
            );
            assert_eq!(reading.qdd_true[i], a, "qdd[{i}]");
        }
    }

    #[test]
    fn the_reported_disturbance_is_the_acceleration_the_force_does_not_explain() {
        let mut plant = LoopbackPlant::new(&task1());
        plant.write(&[3.0; CHANNELS]).unwrap();
        plant.advance().unwrap();
        let r = plant.read().unwrap();
        for (i, b) in LOOPBACK_INPUT_GAIN.iter().enumerate() {
            let xi = r.qdd_true[i] - b * r.u_applied[i];
            assert!((xi - r.disturbance_true[i]).abs() < 1e-12, "channel {i}");
        }
    }

    #[cfg(feature = "simulator")]
    #[test]
    fn the_loopback_gains_are_the_default_models_at_the_task1_start() {
        let b0 = plant_sim::nominal_b0(&plant_sim::default_model(), &task1().initial.q);
        for i in 0..CHANNELS {
            let ratio = LOOPBACK_INPUT_GAIN[i] / b0[i];
            assert!((ratio - 1.0).abs() < 1e-5, "channel {i}: {ratio}");
        }
    }
}
