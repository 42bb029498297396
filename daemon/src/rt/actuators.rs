//! Thrust allocation in the loop (scenario `[actuation]`, docs/actuation.md): the law's
//! generalized force becomes thruster setpoints, and the command's force becomes what the
//! thrusters can attain of it.
//!
//! Per tick: the known failures due are told to the allocator; the vehicle's six channels of
//! the guarded command, `tau_q`, become the body wrench at the state's attitude (`tau_b =
//! J' tau_q`); [`Allocator::solve`] (warm-started from the last tick, no heap) gives the
//! thrusts; their attained wrench goes back to q-coordinates and replaces the demand in the
//! command, so the observers, which take the command as the force applied, are not wound up by
//! a saturated demand. The joint torques go to the joint drives as they are.

use auvms_actuation::{Allocator, Thruster, MAX_THRUSTERS};
use auvms_config::ConfigError;
use auvms_model::kinematics::Attitude;
use auvms_scenario::{Scenario, ThrusterFailure};
use ipc_types::{ActuatorCommand, CHANNELS, JOINTS};

// The command's setpoints are the allocator's, one for one.
const _: () = assert!(ipc_types::MAX_THRUSTERS == MAX_THRUSTERS);

/// A thrust counts as at its bound within this fraction of the bound (or 1 mN).
const AT_BOUND_RELATIVE: f64 = 1e-9;
/// A demand counts as attained when the attained wrench is this close to it, relative to
/// its norm (or 1 mN, 1 mN m): the allocator's regularisation moves it by about `1e-8`.
const ATTAINED_RELATIVE: f64 = 1e-6;

/// The allocator of a scenario's vehicle and the failures it is told of.
#[derive(Debug, Clone)]
pub struct ThrustAllocation {
    allocator: Allocator,
    thrusters: Vec<Thruster>,
    /// The failures known to the allocator, in time order; `next_known` is the first not told.
    known: Vec<ThrusterFailure>,
    next_known: usize,
    period_s: f64,
}

impl ThrustAllocation {
    /// The allocation of `scenario`'s vehicle at period `period_s`; `None` for the ideal
    /// actuator.
    pub fn for_scenario(scenario: &Scenario, period_s: f64) -> Result<Option<Self>, ConfigError> {
        let Some(vehicle) = scenario.vehicle()? else {
            return Ok(None);
        };
        let mut known: Vec<ThrusterFailure> = scenario
            .actuation
            .iter()
            .flat_map(|a| a.failures.iter().copied())
            .filter(|f| f.known_to_allocator)
            .collect();
        known.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
        Ok(Some(Self {
            allocator: vehicle.allocator(),
            thrusters: vehicle.thrusters.clone(),
            known,
            next_known: 0,
            period_s,
        }))
    }

    /// A new run: the allocator as the vehicle file has it, nothing failed yet.
    pub fn start_run(&mut self) {
        for (i, t) in self.thrusters.iter().enumerate() {
            self.allocator.set_efficiency(i, t.efficiency);
        }
        self.next_known = 0;
    }

    /// Allocates the finite command `u` at time `time_s` and configuration `q`: its first six
    /// channels become the attained generalized force. Returns the actuators' part of the
    /// command.
    pub fn allocate(
        &mut self,
        time_s: f64,
        q: &[f64; CHANNELS],
        u: &mut [f64; CHANNELS],
    ) -> ActuatorCommand {
        while let Some(f) = self.known.get(self.next_known) {
            if f.at_s > time_s {
                break;
            }
            self.allocator.set_efficiency(f.thruster, f.efficiency);
            self.next_known += 1;
        }
        let attitude = Attitude::new(q[3], q[4], q[5]);
        let demand = attitude.body_wrench(&[u[0], u[1], u[2], u[3], u[4], u[5]]);
        let allocation = self.allocator.solve(&demand);
        u[..6].copy_from_slice(&attitude.generalized_force(&allocation.attained));
        let mut out = ActuatorCommand {
            wrench_demand: demand,
            wrench_attained: allocation.attained,
            thrusts_n: allocation.thrusts_n,
            thruster_count: self.thrusters.len() as u32,
            saturation: saturation_flags(&demand, &allocation.attained, allocation.saturated),
            ..ActuatorCommand::default()
        };
        for (i, t) in self.thrusters.iter().enumerate() {
            let thrust = allocation.thrusts_n[i];
            let [lower, upper] = self.allocator.bounds(i);
            let near =
                |bound: f64| (thrust - bound).abs() <= (AT_BOUND_RELATIVE * bound.abs()).max(1e-3);
            if upper > lower && (near(lower) || near(upper)) {
                out.saturation |= 1 << i;
            }
            out.thruster_commands[i] =
                t.command_for(thrust, self.allocator.efficiency(i), self.period_s);
        }
        let joints: [f64; JOINTS] = std::array::from_fn(|j| u[6 + j]);
        out.joint_torques_n_m = joints;
        out
    }
}

/// The [`ActuatorCommand::SATURATED`] and [`ActuatorCommand::AT_BOUND`] bits of an allocation.
fn saturation_flags(demand: &[f64; 6], attained: &[f64; 6], at_bound: bool) -> u32 {
    let norm = |v: &[f64; 6]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let residual: [f64; 6] = std::array::from_fn(|i| attained[i] - demand[i]);
    let mut flags = 0;
    if norm(&residual) > (ATTAINED_RELATIVE * norm(demand)).max(1e-3) {
        flags |= ActuatorCommand::SATURATED;
    }
    if at_bound {
        flags |= ActuatorCommand::AT_BOUND;
    }
    flags
}

#[cfg(test)]
mod tests {
    use super::*;

    const PERIOD_S: f64 = 1e-3;

    fn allocation(failure: &str) -> ThrustAllocation {
        let text = auvms_scenario::builtin::TASK1_TOML.replacen(
            "\n[initial]",
            &format!("\n[actuation]\nvehicle = \"paper_8_vectored\"\n{failure}\n[initial]"),
            1,
        );
        let scenario: Scenario =
            auvms_config::parse_toml(&text, std::path::Path::new("test.toml")).unwrap();
        ThrustAllocation::for_scenario(&scenario, PERIOD_S)
            .unwrap()
            .unwrap()
    }

    const KNOWN_FAILURE: &str = "[[actuation.failures]]\nthruster = 0\nat_s = 1.0\nefficiency = 0.0\nknown_to_allocator = true\n";

    #[test]
    fn an_attainable_demand_is_commanded_as_it_is_at_any_attitude() {
        let mut a = allocation("");
        let q = [1.0, 2.0, 3.0, 0.2, -0.1, 0.7, 0.5, 0.3, 0.2];
        let demand = [300.0, -200.0, 100.0, 40.0, -30.0, 20.0, 5.0, 6.0, 7.0];
        let mut u = demand;
        let out = a.allocate(0.0, &q, &mut u);
        for i in 0..CHANNELS {
            assert!((u[i] - demand[i]).abs() < 1e-5, "channel {i}: {u:?}");
        }
        assert_eq!(out.saturation & ActuatorCommand::SATURATED, 0);
        assert_eq!(out.thruster_count, 8);
        assert_eq!(out.joint_torques_n_m, [5.0, 6.0, 7.0]);
        // The body wrench is the generalized force seen from the hull.
        let back = Attitude::new(q[3], q[4], q[5]).generalized_force(&out.wrench_demand);
        for i in 0..6 {
            assert!((back[i] - demand[i]).abs() < 1e-9);
        }
        assert!(out.thruster_commands.iter().all(|c| c.is_finite()));
    }

    #[test]
    fn a_known_failure_is_allocated_around_from_its_time_on() {
        let mut a = allocation(KNOWN_FAILURE);
        let q = [0.0; CHANNELS];
        let demand = [400.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let before = a.allocate(0.999, &q, &mut demand.clone());
        assert!(before.thrusts_n[0].abs() > 1.0, "{:?}", before.thrusts_n);
        let mut u = demand;
        let after = a.allocate(1.0, &q, &mut u);
        assert_eq!(after.thrusts_n[0], 0.0);
        assert_eq!(after.thruster_commands[0], 0.0);
        assert!((u[0] - 400.0).abs() < 1e-5, "the others attain it: {u:?}");
        a.start_run();
        let again = a.allocate(0.0, &q, &mut demand.clone());
        assert!(again.thrusts_n[0].abs() > 1.0, "a new run starts unfailed");
    }

    #[test]
    fn an_unattainable_demand_is_flagged_and_commanded_as_attained() {
        let mut a = allocation("");
        let q = [0.0; CHANNELS];
        let mut u = [5000.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let out = a.allocate(0.0, &q, &mut u);
        assert!(out.saturated());
        assert_ne!(out.saturation & ActuatorCommand::AT_BOUND, 0);
        assert!(u[0] < 5000.0 && u[0] > 1000.0, "{u:?}");
        assert_eq!(u[0], out.wrench_attained[0]);
    }
}
