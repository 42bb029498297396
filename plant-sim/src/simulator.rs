//! The plant as a stepped simulator: one call advances one control period.
//!
//! Per period: clamp the input to the actuator limits, apply the payload schedule, hold the
//! input, the current and the noise part of `tau_o` constant, integrate with RK4 sub-steps,
//! then report `q`, `q'`, the true `q''` at the end of the period (with the input that was
//! held) and the true total disturbance `xi_i = q_i'' - b0_i u_i` (eq. 23). With a vehicle
//! (`[actuation]`), the bodies get what its actuators deliver ([`crate::actuators`]).

use crate::dynamics::Dynamics;
use crate::params::ModelParams;
use auvms_config::ConfigError;
use auvms_scenario::{density_at, DensityChange, Scenario};

use crate::actuators::VehicleActuators;
use crate::current::OceanCurrent;
use crate::disturbance::OtherDisturbance;
use crate::dynamics::{
    index, q_to_quasi, quasi_to_q, Environment, InputResponse, StateVector, Vector9, DOF,
};
use crate::integrator::{rk4_step, rk4_step_from};
use crate::model::payload::PayloadModel;
use crate::model::AuvmsModel;
use auvms_actuation::MAX_THRUSTERS;

/// Why a simulator could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("model: {0}")]
    Model(ConfigError),
    #[error("scenario: {0}")]
    Scenario(ConfigError),
}

/// What the plant reports after each period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantSnapshot {
    /// Simulated time since the start of the run, s.
    pub time_s: f64,
    /// `q = [x, y, z, phi, theta, psi, th1, th2, th3]`, m and rad.
    pub q: [f64; DOF],
    /// `q'` (Euler-angle rates, not body rates), m/s and rad/s.
    pub qd: [f64; DOF],
    /// True `q''` at `time_s`, with the input of the period just ended.
    pub qdd_true: [f64; DOF],
    /// `xi_i = q_i'' - b0_i u_i`, in the units of `q''`.
    pub disturbance_true: [f64; DOF],
    /// The input after clamping to the actuator limits (what the plant applied), N, N m.
    /// With a vehicle (`[actuation]`), the force the command asked of the actuators (its
    /// attained wrench and joint torques), clamped alike: what a vehicle's driver knows it
    /// was told; what the actuators delivered instead is part of the disturbance.
    pub u_applied: [f64; DOF],
    pub payload_attached: bool,
}

#[derive(Debug, Clone, PartialEq)]
struct ScheduledPayload {
    model: PayloadModel,
    mass_kg: f64,
    density_kg_m3: f64,
    attach_step: u64,
    detach_step: Option<u64>,
}

/// The coupled 9-DOF plant over one scenario.
#[derive(Debug, Clone)]
pub struct Simulator {
    model: AuvmsModel,
    /// The model file at the density the model was derived at: re-derived when the water's
    /// density changes (in place, no allocation).
    params: ModelParams,
    /// The model file's own density, kg/m^3.
    initial_density_kg_m3: f64,
    /// The scenario's density changes (`auvms_scenario::density_at`).
    density_changes: Vec<DensityChange>,
    period_s: f64,
    substeps: usize,
    x: StateVector,
    step_index: u64,
    limits: [f64; DOF],
    b0: [f64; DOF],
    current: OceanCurrent,
    disturbance: OtherDisturbance,
    payloads: Vec<ScheduledPayload>,
    attached: Option<usize>,
    snapshot: PlantSnapshot,
    diverged: bool,
    /// The state rate at the current state for `last_input` and how it changes with the
    /// input: the next step's first RK4 stage without another dynamics pass.
    first_stage: Option<(StateVector, Vector9, InputResponse)>,
    /// The thrusters and joint drives, `None` for the ideal actuator.
    actuators: Option<VehicleActuators>,
}

impl Simulator {
    pub fn new(model: &ModelParams, scenario: &Scenario) -> Result<Self, SimError> {
        model.validate().map_err(SimError::Model)?;
        scenario.validate().map_err(SimError::Scenario)?;
        let derived = AuvmsModel::new(model);
        let period_s = model.integrator.period_s;
        let to_step = |t: f64| (t / period_s).round() as u64;
        let payloads = scenario
            .payload
            .iter()
            .map(|p| ScheduledPayload {
                model: derived.payload(p.mass_kg, p.density_kg_m3),
                mass_kg: p.mass_kg,
                density_kg_m3: p.density_kg_m3,
                attach_step: to_step(p.attach_s),
                detach_step: p.detach_s.map(to_step),
            })
            .collect();

        let mut x = crate::dynamics::state_at_rest(&scenario.initial.q);
        let frames = derived.frames_of(&x);
        let zeta = q_to_quasi(&frames) * Vector9::from(scenario.initial.qd);
        x.fixed_rows_mut::<9>(index::NU).copy_from(&zeta);

        let b0 = derived.nominal_b0(&scenario.initial.q);
        let actuators = scenario
            .vehicle()
            .map_err(SimError::Scenario)?
            .map(|vehicle| {
                let failures = scenario
                    .actuation
                    .as_ref()
                    .map_or(&[][..], |a| &a.failures[..]);
                VehicleActuators::new(&vehicle, failures, period_s)
            });
        let mut sim = Self {
            model: derived,
            params: model.clone(),
            initial_density_kg_m3: model.water.density_kg_m3,
            density_changes: scenario.density_changes.clone(),
            period_s,
            substeps: model.integrator.substeps,
            x,
            step_index: 0,
            limits: scenario.actuator_limits,
            b0,
            current: OceanCurrent::new(&scenario.current, period_s, scenario.seed),
            disturbance: OtherDisturbance::new(&scenario.disturbance, period_s, scenario.seed),
            payloads,
            attached: None,
            snapshot: PlantSnapshot {
                time_s: 0.0,
                q: scenario.initial.q,
                qd: scenario.initial.qd,
                qdd_true: [0.0; DOF],
                disturbance_true: [0.0; DOF],
                u_applied: [0.0; DOF],
                payload_attached: false,
            },
            diverged: false,
            first_stage: None,
            actuators,
        };
        // A payload scheduled from t = 0 is already held: it moves with the arm from the start
        // (no grab), so the scenario's initial rates stand.
        sim.attached = sim.due_payload();
        sim.report(&Vector9::zeros(), &Vector9::zeros());
        Ok(sim)
    }

    /// Advance one control period holding `u` (q-coordinates) constant; `u` is clamped to the
    /// actuator limits; a non-finite `u_i` is treated as 0. Allocation-free. With a vehicle,
    /// its thrusters get no command ([`Self::step_with_thrusters`]).
    pub fn step(&mut self, u: &[f64; DOF]) {
        self.step_with_thrusters(u, &[0.0; MAX_THRUSTERS]);
    }

    /// [`Self::step`] with the thrusters' commands (their models' units): with a vehicle the
    /// bodies get what its thrusters and joint drives deliver from `thruster_commands` and
    /// `u`'s joint torques, and the state reports `u` as applied; the ideal actuator applies
    /// `u` and ignores the thruster commands.
    pub fn step_with_thrusters(
        &mut self,
        u: &[f64; DOF],
        thruster_commands: &[f64; MAX_THRUSTERS],
    ) {
        let mut commanded = Vector9::zeros();
        for i in 0..DOF {
            let ui = if u[i].is_finite() { u[i] } else { 0.0 };
            commanded[i] = ui.clamp(-self.limits[i], self.limits[i]);
        }
        let t0 = self.time_s();
        let applied = match &mut self.actuators {
            None => commanded,
            Some(actuators) => {
                let q = self.snapshot.q;
                Vector9::from(actuators.step(t0, &q, &commanded.into(), thruster_commands))
            }
        };
        self.follow_density(t0);
        let h = self.period_s / self.substeps as f64;
        let env = Environment {
            current_ned_m_s: self.current.velocity_ned_m_s(),
            current_accel_ned_m_s2: self.current.acceleration_ned_m_s2(),
            payload: self.attached.map(|i| &self.payloads[i].model),
        };
        let (model, disturbance) = (&self.model, &self.disturbance);
        let rate = |t: f64, x: &StateVector| {
            let u_total = applied + disturbance.at(t);
            model.state_rate(x, &u_total, &env)
        };
        let mut x = self.x;
        let mut ok = true;
        let first = self
            .first_stage
            .take()
            .map(|(rate0, u0, response)| response.rate_with(&rate0, &(applied - u0)));
        for k in 0..self.substeps {
            let t = t0 + k as f64 * h;
            let next = match (k, &first) {
                (0, Some(k1)) => rk4_step_from(&x, k1, t, h, rate),
                _ => rk4_step(&x, t, h, rate),
            };
            match next {
                Some(next) => x = next,
                None => {
                    ok = false;
                    break;
                }
            }
        }
        if ok && x.iter().all(|v| v.is_finite()) {
            self.x = x;
        } else {
            // Hold the last good configuration at rest rather than publish NaN.
            self.diverged = true;
            self.x.fixed_rows_mut::<9>(index::NU).fill(0.0);
        }
        self.step_index += 1;
        self.current.advance();
        self.disturbance.advance();
        self.apply_payload_schedule();
        self.report(&applied, &commanded);
    }

    /// The thrust each thruster delivered over the last step, N; `None` for the ideal
    /// actuator.
    pub fn thrusts_n(&self) -> Option<&[f64; MAX_THRUSTERS]> {
        self.actuators.as_ref().map(VehicleActuators::thrusts_n)
    }

    /// The state after the last step.
    pub fn snapshot(&self) -> PlantSnapshot {
        self.snapshot
    }

    /// The control period, s.
    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    /// `b0_i = (M^-1)_ii` at the scenario's initial configuration (what xi uses).
    pub fn nominal_b0(&self) -> [f64; DOF] {
        self.b0
    }

    /// Simulated time, s.
    pub fn time_s(&self) -> f64 {
        self.step_index as f64 * self.period_s
    }

    /// The integrated state `[eta, theta, nu, theta', shedding phases]`.
    pub fn state(&self) -> &StateVector {
        &self.x
    }

    /// The derived model.
    pub fn model(&self) -> &AuvmsModel {
        &self.model
    }

    /// The payload held now, if any.
    pub fn payload(&self) -> Option<&PayloadModel> {
        self.attached.map(|i| &self.payloads[i].model)
    }

    /// Kinetic energy of the bodies and the water they carry, J.
    pub fn kinetic_energy(&self) -> f64 {
        self.model.kinetic_energy(&self.x, self.payload())
    }

    /// Total linear momentum and angular momentum about the NED origin (NED).
    pub fn momentum_ned(&self) -> ([f64; 3], [f64; 3]) {
        let (p, l) = self.model.momentum_ned(&self.x, self.payload());
        (p.into(), l.into())
    }

    /// The current now: `[speed m/s, heading deg, elevation deg]`.
    pub fn current_polar(&self) -> [f64; 3] {
        self.current.polar()
    }

    /// True once a step failed to produce a finite state (the plant then holds still).
    pub fn diverged(&self) -> bool {
        self.diverged
    }

    /// Re-derives the model (added mass, buoyancy, damping, drag: everything the density
    /// enters) when the scenario's density at `time_s` differs from the one it has. Only while
    /// a change runs; the density is held over each period.
    fn follow_density(&mut self, time_s: f64) {
        let density = density_at(&self.density_changes, self.initial_density_kg_m3, time_s);
        if density == self.params.water.density_kg_m3 {
            return;
        }
        self.params.water.density_kg_m3 = density;
        self.model = AuvmsModel::new(&self.params);
        for p in &mut self.payloads {
            p.model = self.model.payload(p.mass_kg, p.density_kg_m3);
        }
        // The first stage was evaluated with the old coefficients.
        self.first_stage = None;
    }

    /// The water's density now, kg/m^3.
    pub fn water_density_kg_m3(&self) -> f64 {
        self.params.water.density_kg_m3
    }

    /// Picks up or drops off the scheduled payloads due at the current time. A pick-up is an
    /// inelastic grab of a payload at rest: the generalized momentum `M zeta` is conserved,
    /// so `zeta+ = M_new^-1 M_old zeta-`; a drop-off lets the payload go with its velocity.
    fn apply_payload_schedule(&mut self) {
        let due = self.due_payload();
        if due == self.attached {
            return;
        }
        if let Some(new) = due {
            let frames = self.model.frames_of(&self.x);
            let old_m = self
                .model
                .mass_matrix_quasi(&frames.placements, self.payload());
            let new_m = self
                .model
                .mass_matrix_quasi(&frames.placements, Some(&self.payloads[new].model));
            let zeta: Vector9 = self.x.fixed_rows::<9>(index::NU).into_owned();
            if let Some(chol) = new_m.cholesky() {
                let after = chol.solve(&(old_m * zeta));
                self.x.fixed_rows_mut::<9>(index::NU).copy_from(&after);
            }
        }
        self.attached = due;
        self.snapshot.payload_attached = due.is_some();
    }

    /// The scheduled payload that should be held now.
    fn due_payload(&self) -> Option<usize> {
        let k = self.step_index;
        self.payloads
            .iter()
            .position(|p| k >= p.attach_step && p.detach_step.is_none_or(|d| k < d))
    }

    /// The snapshot after a step with `applied` on the bodies, `reported` as the input
    /// applied (the same for the ideal actuator).
    fn report(&mut self, applied: &Vector9, reported: &Vector9) {
        let zeta: Vector9 = self.x.fixed_rows::<9>(index::NU).into_owned();
        let t = self.time_s();
        let env = Environment {
            current_ned_m_s: self.current.velocity_ned_m_s(),
            current_accel_ned_m_s2: self.current.acceleration_ned_m_s2(),
            payload: self.payload(),
        };
        let u_total = applied + self.disturbance.at(t);
        let evaluation = self.model.evaluate(&self.x, &u_total, &env);
        // The evaluation already holds this configuration's transforms.
        let qd = match &evaluation {
            Some(e) => e.input_response.quasi_to_q(&zeta),
            None => quasi_to_q(&self.model.frames_of(&self.x)) * zeta,
        };
        let qdd = evaluation.as_ref().map_or(Vector9::zeros(), |e| e.qdd);
        self.first_stage = evaluation.map(|e| (e.state_rate, *applied, e.input_response));
        let s = &mut self.snapshot;
        s.time_s = t;
        for i in 0..DOF {
            s.q[i] = self.x[index::ETA + i];
            s.qd[i] = qd[i];
            s.qdd_true[i] = qdd[i];
            s.disturbance_true[i] = qdd[i] - self.b0[i] * reported[i];
            s.u_applied[i] = reported[i];
        }
        s.payload_attached = self.attached.is_some();
    }
}

/// `b0` is the nominal model's, computed in one place for the plant and the controller alike.
pub use auvms_model::mass::{largest_b0, nominal_b0};
