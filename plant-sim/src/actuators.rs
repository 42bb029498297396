//! The vehicle's thrusters and joint drives between the command and the bodies (scenario
//! `[actuation]`, docs/actuation.md).
//!
//! Per period: the failures due are applied; each thruster steps from its command to the
//! thrust it delivers ([`ThrusterState`]), each joint drive from its torque command
//! ([`JointDrive`]); the thrusts' body wrench `B u` (the allocator's own `B`) becomes the
//! generalized force at the vehicle's attitude, `tau_q = J^-T tau_b`. Everything is sized at
//! start-up: no allocation per step.

use auvms_actuation::{Actuation, ConfigurationMatrix, JointDrive, ThrusterState, MAX_THRUSTERS};
use auvms_model::kinematics::Attitude;
use auvms_scenario::ThrusterFailure;
use nalgebra::SVector;

use crate::dynamics::DOF;

/// The vehicle's actuators as the plant steps them.
#[derive(Debug, Clone)]
pub struct VehicleActuators {
    thrusters: Vec<ThrusterState>,
    joints: Vec<JointDrive>,
    b: ConfigurationMatrix,
    /// The scenario's failures, in time order; `next_failure` is the first not yet applied.
    failures: Vec<ThrusterFailure>,
    next_failure: usize,
    thrusts_n: [f64; MAX_THRUSTERS],
}

impl VehicleActuators {
    /// `vehicle`'s actuators at rest, stepped every `period_s`, with `failures` to come.
    pub fn new(vehicle: &Actuation, failures: &[ThrusterFailure], period_s: f64) -> Self {
        let mut failures = failures.to_vec();
        failures.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
        Self {
            thrusters: vehicle.thruster_states(period_s),
            joints: vehicle.joint_drives(period_s),
            b: *vehicle.allocator().configuration(),
            failures,
            next_failure: 0,
            thrusts_n: [0.0; MAX_THRUSTERS],
        }
    }

    /// One period from `time_s` at configuration `q`: the thrusters on `thruster_commands`
    /// (their models' units), the joint drives on `u`'s joint torques. Returns the
    /// generalized force the actuators deliver, N and N m in q-coordinates.
    pub fn step(
        &mut self,
        time_s: f64,
        q: &[f64; DOF],
        u: &[f64; DOF],
        thruster_commands: &[f64; MAX_THRUSTERS],
    ) -> [f64; DOF] {
        while let Some(f) = self.failures.get(self.next_failure) {
            if f.at_s > time_s {
                break;
            }
            if let Some(t) = self.thrusters.get_mut(f.thruster) {
                t.set_efficiency(f.efficiency);
            }
            self.next_failure += 1;
        }
        for (i, t) in self.thrusters.iter_mut().enumerate() {
            self.thrusts_n[i] = t.step(thruster_commands[i]);
        }
        let wrench = self.b * SVector::<f64, MAX_THRUSTERS>::from(self.thrusts_n);
        let body = [
            wrench[0], wrench[1], wrench[2], wrench[3], wrench[4], wrench[5],
        ];
        let generalized = Attitude::new(q[3], q[4], q[5]).generalized_force(&body);
        let mut out = [0.0; DOF];
        out[..6].copy_from_slice(&generalized);
        for (j, drive) in self.joints.iter_mut().enumerate() {
            out[6 + j] = drive.step(u[6 + j]);
        }
        out
    }

    /// The thrust each thruster delivered over the last period, N (zero past the count).
    pub fn thrusts_n(&self) -> &[f64; MAX_THRUSTERS] {
        &self.thrusts_n
    }
}
