//! Equations of motion of the coupled vehicle-arm system (paper eq. 1):
//!
//! `M(theta) zeta' + b(eta, theta, zeta, v_c) = tau_zeta`,   `zeta = [nu; theta']`
//!
//! in the quasi-velocities `zeta` (body velocity `nu` of the hull, joint rates). Per body i
//! with spatial velocity `v_i`, velocity relative to the water `v_r,i = v_i - v_c,i`, rigid
//! inertia `I_i` and added mass `A_i` (Fossen's `M_RB v' + C_RB(v) v + M_A v_r' + C_A(v_r) v_r
//! + D(v_r) v_r + g = tau`, written per body as Kirchhoff's equations):
//!
//! `f_i = I_i a_i + v_i x* I_i v_i + A_i (a_i - a_c,i) + v_r,i x* A_i v_r,i - f_ext,i`
//!
//! with `f_ext` the damping, drag, lift (eqs. 6-8), weight and buoyancy (eq. 4). The rigid
//! terms use the absolute velocity; for a current that is uniform and constant over the step
//! this equals Fossen's `C_RB(nu_r) nu_r` form (his Property 8.1) and is exact for any other.
//! The current is held constant over each control period, so the water's acceleration seen
//! in a body frame is only `a_c = [-w x v_c; 0]`.
//!
//! `M` is the composite-rigid-body mass matrix with the added mass inside (never a lagged
//! force), `b` the recursive Newton-Euler pass with `zeta' = 0` (McMillan, Orin and McGhee
//! 1995); `zeta'` comes from a 9x9 Cholesky solve. Everything is on the stack.

use nalgebra::{Cholesky, Matrix3, SMatrix, SVector, Vector3, Vector6, U9};

use crate::hydro::{vehicle_damping, StripCylinder};
use crate::kinematics::Attitude;
use crate::model::payload::PayloadModel;
use crate::model::{AuvmsModel, LINKS};
use crate::spatial::{ang, cross_force, cross_motion, join, lin, Placement};

/// Degrees of freedom.
pub const DOF: usize = 9;
/// Length of the integrated state.
pub const STATE_LEN: usize = 21;
pub type Matrix9 = SMatrix<f64, DOF, DOF>;
pub type Vector9 = SVector<f64, DOF>;
/// `[eta (6), theta (3), nu (6), theta' (3), shedding phases (3)]`.
pub type StateVector = SVector<f64, STATE_LEN>;

/// Offsets into [`StateVector`].
pub mod index {
    /// `eta = [x, y, z, phi, theta, psi]`, NED m and rad.
    pub const ETA: usize = 0;
    /// Joint angles, rad.
    pub const JOINT: usize = 6;
    /// `nu = [u, v, w, p, q, r]`, body frame.
    pub const NU: usize = 9;
    /// Joint rates, rad/s.
    pub const JOINT_RATE: usize = 15;
    /// Vortex-shedding phase of each link's lift, rad.
    pub const PHASE: usize = 18;
}

/// What the surroundings are during one evaluation.
#[derive(Debug, Clone, Copy)]
pub struct Environment<'a> {
    /// Water velocity in NED, m/s.
    pub current_ned_m_s: Vector3<f64>,
    pub payload: Option<&'a PayloadModel>,
}

impl Environment<'_> {
    pub const STILL: Environment<'static> = Environment {
        current_ned_m_s: Vector3::new(0.0, 0.0, 0.0),
        payload: None,
    };
}

/// Where every body is for one configuration.
#[derive(Debug, Clone, Copy)]
pub struct Frames {
    pub attitude: Attitude,
    /// Body 0 to NED.
    pub body_to_ned: Matrix3<f64>,
    /// Link i in its parent (the hull for link 0).
    pub placements: [Placement; LINKS],
    /// Each body's frame to NED: hull, links.
    pub to_ned: [Matrix3<f64>; LINKS + 1],
}

/// Result of one evaluation of the dynamics.
#[derive(Debug, Clone)]
pub struct Evaluation {
    pub state_rate: StateVector,
    /// `q''` in q-coordinates.
    pub qdd: Vector9,
    /// How `zeta'` at this state answers a change of the input.
    pub input_response: InputResponse,
}

/// `zeta'` is affine in the input: `d zeta' = M^-1 T^T d u_q`. Kept from one evaluation so
/// that the same state with another input costs two triangular solves, not a dynamics pass.
#[derive(Debug, Clone)]
pub struct InputResponse {
    mass: Cholesky<f64, U9>,
    ned_to_body: Matrix3<f64>,
    rate_transform_t: Matrix3<f64>,
}

impl InputResponse {
    /// The state rate after changing the input by `du_q`, from `rate` at the old input.
    pub fn rate_with(&self, rate: &StateVector, du_q: &Vector9) -> StateVector {
        let mut tau = *du_q;
        let lin = self.ned_to_body * Vector3::new(du_q[0], du_q[1], du_q[2]);
        let ang = self.rate_transform_t * Vector3::new(du_q[3], du_q[4], du_q[5]);
        tau.fixed_rows_mut::<3>(0).copy_from(&lin);
        tau.fixed_rows_mut::<3>(3).copy_from(&ang);
        let d_zeta_dot = self.mass.solve(&tau);
        let mut out = *rate;
        let mut zeta_dot = out.fixed_rows_mut::<9>(index::NU);
        zeta_dot += d_zeta_dot;
        out
    }
}

impl AuvmsModel {
    /// Frames of the configuration in `x`.
    pub fn frames(&self, x: &StateVector) -> Frames {
        let attitude = Attitude::new(x[index::ETA + 3], x[index::ETA + 4], x[index::ETA + 5]);
        let body_to_ned = attitude.rotation();
        let joint = |i: usize| x[index::JOINT + i] + self.links[i].theta_offset_rad();
        let first = Placement {
            rotation: crate::spatial::rot_z(joint(0)),
            position: self.mount_m,
        };
        let placements = [
            first,
            self.links[0].child_placement(x[index::JOINT + 1], self.links[1].theta_offset_rad()),
            self.links[1].child_placement(x[index::JOINT + 2], self.links[2].theta_offset_rad()),
        ];
        let mut to_ned = [body_to_ned; LINKS + 1];
        for i in 0..LINKS {
            to_ned[i + 1] = to_ned[i] * placements[i].rotation;
        }
        Frames {
            attitude,
            body_to_ned,
            placements,
            to_ned,
        }
    }

    /// `M(theta)` in quasi-velocities by the composite-rigid-body algorithm.
    pub fn mass_matrix_quasi(&self, frames: &Frames, payload: Option<&PayloadModel>) -> Matrix9 {
        let mut composite = [0, 1, 2, 3].map(|i| self.body_inertia(i, payload).total);
        for i in (1..=LINKS).rev() {
            let up = frames.placements[i - 1].inertia_to_parent(&composite[i]);
            composite[i - 1] += up;
        }
        let mut m = Matrix9::zeros();
        m.fixed_view_mut::<6, 6>(0, 0).copy_from(&composite[0]);
        for (i, body) in composite.iter().enumerate().skip(1) {
            // Force needed to give joint i unit acceleration, carried down the chain.
            let mut f: Vector6<f64> = body.column(5).into_owned();
            let col = 5 + i;
            m[(col, col)] = f[5];
            for j in (1..=i).rev() {
                f = frames.placements[j - 1].force_to_parent(&f);
                if j > 1 {
                    m[(5 + j - 1, col)] = f[5];
                    m[(col, 5 + j - 1)] = f[5];
                }
            }
            for r in 0..6 {
                m[(r, col)] = f[r];
                m[(col, r)] = f[r];
            }
        }
        m
    }

    /// Bias forces `b` (everything but `M zeta'`) by recursive Newton-Euler with `zeta' = 0`,
    /// and the links' shedding-phase rates.
    pub fn bias(
        &self,
        frames: &Frames,
        x: &StateVector,
        env: &Environment,
    ) -> (Vector9, Vector3<f64>) {
        let rho = self.water.density_kg_m3;
        let g = self.water.gravity_m_s2;
        let gravity_ned = Vector3::new(0.0, 0.0, g);

        let mut velocity = [Vector6::zeros(); LINKS + 1];
        let mut accel = [Vector6::zeros(); LINKS + 1];
        velocity[0] = x.fixed_rows::<6>(index::NU).into_owned();
        for i in 1..=LINKS {
            let rate = x[index::JOINT_RATE + i - 1];
            let joint_motion = Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, rate);
            let p = &frames.placements[i - 1];
            velocity[i] = p.motion_to_child(&velocity[i - 1]) + joint_motion;
            accel[i] = p.motion_to_child(&accel[i - 1]) + cross_motion(&velocity[i], &joint_motion);
        }

        let mut phase_rate = Vector3::zeros();
        let mut force = [Vector6::zeros(); LINKS + 1];
        for i in 0..=LINKS {
            let body = self.body_inertia(i, env.payload);
            let (rigid, added) = (&body.rigid, &body.added);
            let ned_to_body = frames.to_ned[i].transpose();
            let water = ned_to_body * env.current_ned_m_s;
            let gravity = ned_to_body * gravity_ned;
            let v = velocity[i];
            let v_r = v - join(&water, &Vector3::zeros());
            let a_c = join(&(-ang(&v).cross(&water)), &Vector3::zeros());
            let mut f = rigid * accel[i]
                + cross_force(&v, &(rigid * v))
                + added * (accel[i] - a_c)
                + cross_force(&v_r, &(added * v_r));

            let external = if i == 0 {
                let vehicle = &self.vehicle;
                // eq. (4): weight at the CG (origin), buoyancy at the CB.
                let weight = gravity * vehicle.mass_kg;
                let buoyancy = -gravity * (rho * vehicle.displaced_volume_m3);
                join(
                    &(weight + buoyancy),
                    &vehicle.center_of_buoyancy_m.cross(&buoyancy),
                ) + vehicle_damping(vehicle, &v_r)
            } else {
                let link = &self.links[i - 1];
                let net_weight = gravity * (link.mass_kg - rho * link.volume_m3);
                let centre = link.centre_m();
                let cylinder = StripCylinder {
                    flow: &self.flow,
                    axis: link.axis,
                    length_m: link.length_m,
                    radius_m: link.radius_m,
                    strips: self.strips_per_link,
                    density_kg_m3: rho,
                    kinematic_viscosity_m2_s: self.water.kinematic_viscosity_m2_s,
                };
                let (hydro, rate) = cylinder.load(&v, &water, x[index::PHASE + i - 1]);
                phase_rate[i - 1] = rate;
                let mut ext = join(&net_weight, &centre.cross(&net_weight)) + hydro;
                if i == LINKS {
                    if let Some(p) = env.payload {
                        let net = gravity * (p.mass_kg - rho * p.volume_m3);
                        let v_point = lin(&v) + ang(&v).cross(&p.position_m) - water;
                        let drag = -p.drag_factor * v_point.norm() * v_point;
                        let total = net + drag;
                        ext += join(&total, &p.position_m.cross(&total));
                    }
                }
                ext
            };
            f -= external;
            force[i] = f;
        }

        let mut b = Vector9::zeros();
        for i in (1..=LINKS).rev() {
            b[5 + i] = force[i][5];
            let down = frames.placements[i - 1].force_to_parent(&force[i]);
            force[i - 1] += down;
        }
        b.fixed_rows_mut::<6>(0).copy_from(&force[0]);
        (b, phase_rate)
    }

    /// `x'` and `q''` for the generalized force `u_q` in q-coordinates (eq. 21: earth-frame
    /// forces, Euler-angle torques, joint torques), mapped to the quasi-velocities by
    /// `tau_zeta = T^T u_q`, `T = diag(R, T_Theta, 1)` (power equivalence). `None` when `M`
    /// is not positive definite (only possible with a non-finite state).
    pub fn evaluate(
        &self,
        x: &StateVector,
        u_q: &Vector9,
        env: &Environment,
    ) -> Option<Evaluation> {
        let frames = self.frames(x);
        let m = self.mass_matrix_quasi(&frames, env.payload);
        let (b, phase_rate) = self.bias(&frames, x, env);
        let r = frames.body_to_ned;
        let t_theta = frames.attitude.rate_transform();
        let u_lin = Vector3::new(u_q[0], u_q[1], u_q[2]);
        let u_ang = Vector3::new(u_q[3], u_q[4], u_q[5]);
        let mut tau = Vector9::zeros();
        tau.fixed_rows_mut::<3>(0)
            .copy_from(&(r.transpose() * u_lin));
        tau.fixed_rows_mut::<3>(3)
            .copy_from(&(t_theta.transpose() * u_ang));
        for j in 0..LINKS {
            tau[6 + j] = u_q[6 + j];
        }
        let mass = m.cholesky()?;
        let zeta_dot = mass.solve(&(tau - b));

        let v = Vector3::new(x[index::NU], x[index::NU + 1], x[index::NU + 2]);
        let w = Vector3::new(x[index::NU + 3], x[index::NU + 4], x[index::NU + 5]);
        let v_dot = Vector3::new(zeta_dot[0], zeta_dot[1], zeta_dot[2]);
        let w_dot = Vector3::new(zeta_dot[3], zeta_dot[4], zeta_dot[5]);
        let euler_rates = t_theta * w;

        let mut xd = StateVector::zeros();
        xd.fixed_rows_mut::<3>(index::ETA).copy_from(&(r * v));
        xd.fixed_rows_mut::<3>(index::ETA + 3)
            .copy_from(&euler_rates);
        for j in 0..LINKS {
            xd[index::JOINT + j] = x[index::JOINT_RATE + j];
        }
        xd.fixed_rows_mut::<9>(index::NU).copy_from(&zeta_dot);
        xd.fixed_rows_mut::<3>(index::PHASE).copy_from(&phase_rate);

        // q'' = T zeta' + T' zeta: d/dt(R v) = R (v' + w x v), d/dt(T w) = T w' + T' w.
        let mut qdd = Vector9::zeros();
        qdd.fixed_rows_mut::<3>(0)
            .copy_from(&(r * (v_dot + w.cross(&v))));
        let t_dot = frames.attitude.rate_transform_derivative(&euler_rates);
        qdd.fixed_rows_mut::<3>(3)
            .copy_from(&(t_theta * w_dot + t_dot * w));
        for j in 0..LINKS {
            qdd[6 + j] = zeta_dot[6 + j];
        }
        Some(Evaluation {
            state_rate: xd,
            qdd,
            input_response: InputResponse {
                mass,
                ned_to_body: r.transpose(),
                rate_transform_t: t_theta.transpose(),
            },
        })
    }

    /// `M(q)` in q-coordinates, `T^-T M_zeta T^-1`: the paper's `M(q)` of eq. (1), whose
    /// diagonal gives `b0_i = 1 / M_ii` (eq. 23).
    pub fn mass_matrix(&self, q: &[f64; DOF], payload: Option<&PayloadModel>) -> Matrix9 {
        let x = state_at_rest(q);
        let frames = self.frames(&x);
        let m = self.mass_matrix_quasi(&frames, payload);
        let t_inv = q_to_quasi(&frames);
        t_inv.transpose() * m * t_inv
    }

    /// Generalized force of weight and buoyancy in q-coordinates (`-G(q)` of eq. 1): its z
    /// entry is the net vertical force on the whole system (N, positive down).
    pub fn generalized_gravity(
        &self,
        q: &[f64; DOF],
        payload: Option<&PayloadModel>,
    ) -> [f64; DOF] {
        let x = state_at_rest(q);
        let frames = self.frames(&x);
        let env = Environment {
            current_ned_m_s: Vector3::zeros(),
            payload,
        };
        let (b, _) = self.bias(&frames, &x, &env);
        // At rest in still water b is minus the generalized gravity in quasi-coordinates;
        // u_q = T^-T tau_zeta.
        let t_inv = q_to_quasi(&frames);
        let g = -(t_inv.transpose() * b);
        std::array::from_fn(|i| g[i])
    }

    /// Kinetic energy of the bodies and of the water they carry, `0.5 zeta^T M zeta`, J
    /// (the water's share counted at the velocity relative to still water).
    pub fn kinetic_energy(&self, x: &StateVector, payload: Option<&PayloadModel>) -> f64 {
        let frames = self.frames(x);
        let m = self.mass_matrix_quasi(&frames, payload);
        let zeta: Vector9 = x.fixed_rows::<9>(index::NU).into_owned();
        0.5 * zeta.dot(&(m * zeta))
    }

    /// Total linear momentum and angular momentum about the NED origin, both in NED, of the
    /// bodies plus the impulse of the water they carry (Kirchhoff): conserved when no
    /// external force acts.
    pub fn momentum_ned(
        &self,
        x: &StateVector,
        payload: Option<&PayloadModel>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let frames = self.frames(x);
        let m = self.mass_matrix_quasi(&frames, payload);
        let zeta: Vector9 = x.fixed_rows::<9>(index::NU).into_owned();
        let h = m * zeta;
        let r = frames.body_to_ned;
        let linear = r * Vector3::new(h[0], h[1], h[2]);
        let angular_body = r * Vector3::new(h[3], h[4], h[5]);
        let position = Vector3::new(x[index::ETA], x[index::ETA + 1], x[index::ETA + 2]);
        (linear, angular_body + position.cross(&linear))
    }
}

/// A state with configuration `q` and all rates zero.
pub fn state_at_rest(q: &[f64; DOF]) -> StateVector {
    let mut x = StateVector::zeros();
    for i in 0..DOF {
        x[index::ETA + i] = q[i];
    }
    x
}

/// `T^-1`: q-coordinate rates to quasi-velocities, `diag(R^T, T_Theta^-1, 1)`.
pub fn q_to_quasi(frames: &Frames) -> Matrix9 {
    let mut t_inv = Matrix9::identity();
    t_inv
        .fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&frames.body_to_ned.transpose());
    t_inv
        .fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&frames.attitude.rate_transform_inverse());
    t_inv
}

/// `T`: quasi-velocities to q-coordinate rates, `diag(R, T_Theta, 1)`.
pub fn quasi_to_q(frames: &Frames) -> Matrix9 {
    let mut t = Matrix9::identity();
    t.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&frames.body_to_ned);
    t.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&frames.attitude.rate_transform());
    t
}
