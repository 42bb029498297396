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
//! with `f_ext` the damping, drag, lift (eqs. 6-8), weight and buoyancy (eq. 4) and the
//! Froude-Krylov force of accelerating water, `rho V_i a_w` at the body's centre of buoyancy.
//! The rigid terms use the absolute velocity; for a current that is uniform and constant this
//! equals Fossen's `C_RB(nu_r) nu_r` form (his Property 8.1) and is exact for any other. The
//! current's velocity is held over each control period for the drag, and its acceleration
//! `a_w` (NED, `crate::current`) across the period enters in the body frames: the water's
//! acceleration seen in a body frame is `a_c = [R^T a_w - w x v_c; 0]`, so a changing current
//! pushes each body with `(rho V_i + A_i) a_w`.
//!
//! `M` is the composite-rigid-body mass matrix with the added mass inside (never a lagged
//! force; `auvms_model::mass`), `b` the recursive Newton-Euler pass with `zeta' = 0` (McMillan, Orin and McGhee
//! 1995); `zeta'` comes from a 9x9 Cholesky solve. Everything is on the stack.
//!
//! The integrator's stages go through [`Dynamics::state_rate`], which builds each
//! configuration's transforms once (six `sin_cos`, no body-to-NED products: the water and
//! gravity vectors are carried down the chain instead), factors `M` once with a fixed-size
//! `L D L^T` factor and returns only `x'`; [`Dynamics::evaluate`] adds `q''` and keeps the factor.

use nalgebra::{Matrix3, SVector, Vector3, Vector6};

use crate::hydro::{vehicle_damping, StripCylinder};
use auvms_model::bodies::payload::PayloadModel;
use auvms_model::bodies::{AuvmsModel, BodyInertia, LINKS};
use auvms_model::kinematics::Attitude;
use auvms_model::mass::MassFactor;
use auvms_model::spatial::{ang, cross_force, join, lin, Placement};

pub use auvms_model::mass::{q_to_quasi, quasi_to_q, Frames, Matrix9, Vector9, DOF};

/// Length of the integrated state.
pub const STATE_LEN: usize = 21;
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
    /// Water acceleration in NED (the current's time derivative), m/s^2.
    pub current_accel_ned_m_s2: Vector3<f64>,
    pub payload: Option<&'a PayloadModel>,
}

impl Environment<'_> {
    pub const STILL: Environment<'static> = Environment {
        current_ned_m_s: Vector3::new(0.0, 0.0, 0.0),
        current_accel_ned_m_s2: Vector3::new(0.0, 0.0, 0.0),
        payload: None,
    };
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
    mass: MassFactor,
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

    /// `T zeta`: the q-coordinate rates `q'` of the quasi-velocities `zeta` at the evaluated
    /// configuration, from the transforms already at hand.
    pub(crate) fn quasi_to_q(&self, zeta: &Vector9) -> Vector9 {
        let mut qd = *zeta;
        let lin = self
            .ned_to_body
            .tr_mul(&Vector3::new(zeta[0], zeta[1], zeta[2]));
        let ang = self
            .rate_transform_t
            .tr_mul(&Vector3::new(zeta[3], zeta[4], zeta[5]));
        qd.fixed_rows_mut::<3>(0).copy_from(&lin);
        qd.fixed_rows_mut::<3>(3).copy_from(&ang);
        qd
    }
}

/// One evaluation's results that [`Dynamics::evaluate`] needs beyond `x'`.
struct Stage {
    rate: StateVector,
    zeta_dot: Vector9,
    mass: MassFactor,
    attitude: Attitude,
    body_to_ned: Matrix3<f64>,
    rate_transform: Matrix3<f64>,
    euler_rates: Vector3<f64>,
}

/// Kirchhoff's inertial force of one body (Fossen's `M_RB a + C_RB(v) v + M_A (a - a_c) +
/// C_A(v_r) v_r`, eq. 1 per body), with `a_c = [water_accel - w x v_c; 0]` the water's
/// acceleration seen in the body frame (`water_accel` its NED acceleration in this frame): `(I_RB + M_A) a + M_A[:, lin] (w x v_c) + v x* I_RB v + v_r x* M_A v_r`.
/// `accel` is `None` for the hull, whose bias acceleration is zero.
#[inline(always)]
fn inertial_force(
    body: &BodyInertia,
    v: &Vector6<f64>,
    accel: Option<&Vector6<f64>>,
    water: &Vector3<f64>,
    water_accel: &Vector3<f64>,
) -> Vector6<f64> {
    let v_r = Vector6::new(
        v[0] - water[0],
        v[1] - water[1],
        v[2] - water[2],
        v[3],
        v[4],
        v[5],
    );
    let minus_a_c = ang(v).cross(water) - water_accel;
    let mut f = cross_force(v, &(body.rigid * v))
        + cross_force(&v_r, &(body.added * v_r))
        + body.added.fixed_columns::<3>(0) * minus_a_c;
    if let Some(a) = accel {
        f += body.total * a;
    }
    f
}

/// The equations of motion on top of the shared model: what only the simulator needs (bias
/// forces with hydrodynamics, the state rate, energy and momentum checks).
pub trait Dynamics {
    /// Frames of the configuration in `x`.
    fn frames_of(&self, x: &StateVector) -> Frames;
    /// Bias forces `b` (everything but `M zeta'`) by recursive Newton-Euler with `zeta' = 0`,
    /// and the links' shedding-phase rates.
    fn bias(&self, frames: &Frames, x: &StateVector, env: &Environment) -> (Vector9, Vector3<f64>);
    /// `x'` for the generalized force `u_q` in q-coordinates, as [`Dynamics::evaluate`] but
    /// without `q''` and the input response: what an integration stage needs.
    fn state_rate(&self, x: &StateVector, u_q: &Vector9, env: &Environment) -> Option<StateVector>;
    /// `x'` and `q''` for the generalized force `u_q` in q-coordinates (eq. 21: earth-frame
    /// forces, Euler-angle torques, joint torques), mapped to the quasi-velocities by
    /// `tau_zeta = T^T u_q`, `T = diag(R, T_Theta, 1)` (power equivalence). `None` when `M`
    /// is not positive definite (only possible with a non-finite state).
    fn evaluate(&self, x: &StateVector, u_q: &Vector9, env: &Environment) -> Option<Evaluation>;
    /// Generalized force of weight and buoyancy in q-coordinates (`-G(q)` of eq. 1): its z
    /// entry is the net vertical force on the whole system (N, positive down).
    fn generalized_gravity(&self, q: &[f64; DOF], payload: Option<&PayloadModel>) -> [f64; DOF];
    /// Kinetic energy of the bodies and of the water they carry, `0.5 zeta^T M zeta`, J
    /// (the water's share counted at the velocity relative to still water).
    fn kinetic_energy(&self, x: &StateVector, payload: Option<&PayloadModel>) -> f64;
    /// Total linear momentum and angular momentum about the NED origin, both in NED, of the
    /// bodies plus the impulse of the water they carry (Kirchhoff): conserved when no
    /// external force acts.
    fn momentum_ned(
        &self,
        x: &StateVector,
        payload: Option<&PayloadModel>,
    ) -> (Vector3<f64>, Vector3<f64>);
}

/// The configuration `q = [eta; theta]` in `x`.
#[inline]
pub fn configuration(x: &StateVector) -> [f64; DOF] {
    std::array::from_fn(|i| x[index::ETA + i])
}

impl Dynamics for AuvmsModel {
    fn frames_of(&self, x: &StateVector) -> Frames {
        self.frames(&configuration(x))
    }

    fn bias(&self, frames: &Frames, x: &StateVector, env: &Environment) -> (Vector9, Vector3<f64>) {
        newton_euler(self, &frames.body_to_ned, &frames.placements, x, env)
    }

    fn state_rate(&self, x: &StateVector, u_q: &Vector9, env: &Environment) -> Option<StateVector> {
        stage(self, x, u_q, env).map(|s| s.rate)
    }

    fn evaluate(&self, x: &StateVector, u_q: &Vector9, env: &Environment) -> Option<Evaluation> {
        let Stage {
            rate,
            zeta_dot,
            mass,
            attitude,
            body_to_ned: r,
            rate_transform: t_theta,
            euler_rates,
        } = stage(self, x, u_q, env)?;
        let v = Vector3::new(x[index::NU], x[index::NU + 1], x[index::NU + 2]);
        let w = Vector3::new(x[index::NU + 3], x[index::NU + 4], x[index::NU + 5]);
        let v_dot = Vector3::new(zeta_dot[0], zeta_dot[1], zeta_dot[2]);
        let w_dot = Vector3::new(zeta_dot[3], zeta_dot[4], zeta_dot[5]);

        // q'' = T zeta' + T' zeta: d/dt(R v) = R (v' + w x v), d/dt(T w) = T w' + T' w.
        let mut qdd = Vector9::zeros();
        qdd.fixed_rows_mut::<3>(0)
            .copy_from(&(r * (v_dot + w.cross(&v))));
        let t_dot = attitude.rate_transform_derivative(&euler_rates);
        qdd.fixed_rows_mut::<3>(3)
            .copy_from(&(t_theta * w_dot + t_dot * w));
        for j in 0..LINKS {
            qdd[6 + j] = zeta_dot[6 + j];
        }
        Some(Evaluation {
            state_rate: rate,
            qdd,
            input_response: InputResponse {
                mass,
                ned_to_body: r.transpose(),
                rate_transform_t: t_theta.transpose(),
            },
        })
    }

    fn generalized_gravity(&self, q: &[f64; DOF], payload: Option<&PayloadModel>) -> [f64; DOF] {
        let x = state_at_rest(q);
        let frames = self.frames(q);
        let env = Environment {
            current_ned_m_s: Vector3::zeros(),
            current_accel_ned_m_s2: Vector3::zeros(),
            payload,
        };
        let (b, _) = self.bias(&frames, &x, &env);
        // At rest in still water b is minus the generalized gravity in quasi-coordinates;
        // u_q = T^-T tau_zeta.
        let t_inv = q_to_quasi(&frames);
        let g = -(t_inv.transpose() * b);
        std::array::from_fn(|i| g[i])
    }

    fn kinetic_energy(&self, x: &StateVector, payload: Option<&PayloadModel>) -> f64 {
        let frames = self.frames_of(x);
        let m = self.mass_matrix_quasi(&frames.placements, payload);
        let zeta: Vector9 = x.fixed_rows::<9>(index::NU).into_owned();
        0.5 * zeta.dot(&(m * zeta))
    }

    fn momentum_ned(
        &self,
        x: &StateVector,
        payload: Option<&PayloadModel>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let frames = self.frames_of(x);
        let m = self.mass_matrix_quasi(&frames.placements, payload);
        let zeta: Vector9 = x.fixed_rows::<9>(index::NU).into_owned();
        let h = m * zeta;
        let r = frames.body_to_ned;
        let linear = r * Vector3::new(h[0], h[1], h[2]);
        let angular_body = r * Vector3::new(h[3], h[4], h[5]);
        let position = Vector3::new(x[index::ETA], x[index::ETA + 1], x[index::ETA + 2]);
        (linear, angular_body + position.cross(&linear))
    }
}

/// [`Dynamics::bias`] from the hull's attitude and the placements. The water's velocity and
/// gravity are taken into each body's frame by rotating the parent's vectors, one 3x3
/// product per body instead of composing every body's frame to NED.
#[inline]
fn newton_euler(
    model: &AuvmsModel,
    body_to_ned: &Matrix3<f64>,
    placements: &[Placement; LINKS],
    x: &StateVector,
    env: &Environment,
) -> (Vector9, Vector3<f64>) {
    let rho = model.water.density_kg_m3;
    let mut water = body_to_ned.tr_mul(&env.current_ned_m_s);
    let mut water_accel = body_to_ned.tr_mul(&env.current_accel_ned_m_s2);
    // R^T [0, 0, g]: the third row of R.
    let mut gravity = Vector3::new(
        body_to_ned[(2, 0)],
        body_to_ned[(2, 1)],
        body_to_ned[(2, 2)],
    ) * model.water.gravity_m_s2;

    // The hull (body 0): bias acceleration zero.
    let v0: Vector6<f64> = x.fixed_rows::<6>(index::NU).into_owned();
    let mut force = [Vector6::zeros(); LINKS + 1];
    {
        let vehicle = &model.vehicle;
        let v_r = Vector6::new(
            v0[0] - water[0],
            v0[1] - water[1],
            v0[2] - water[2],
            v0[3],
            v0[4],
            v0[5],
        );
        // eq. (4): weight at the CG (origin), buoyancy at the CB.
        let weight = gravity * vehicle.mass_kg;
        let buoyancy = -gravity * (rho * vehicle.displaced_volume_m3);
        // Buoyancy and the Froude-Krylov force both act at the CB.
        let at_cb = buoyancy + water_accel * (rho * vehicle.displaced_volume_m3);
        let external = join(
            &(weight + at_cb),
            &vehicle.center_of_buoyancy_m.cross(&at_cb),
        ) + vehicle_damping(vehicle, &v_r);
        force[0] = inertial_force(
            model.body_inertia(0, env.payload),
            &v0,
            None,
            &water,
            &water_accel,
        ) - external;
    }

    let mut phase_rate = Vector3::zeros();
    let (mut v, mut a) = (v0, Vector6::zeros());
    for i in 1..=LINKS {
        let p = &placements[i - 1];
        let rate = x[index::JOINT_RATE + i - 1];
        // v_i = X v_parent + S qd, a_i = X a_parent + v_i x S qd with S = [0; e_z].
        v = p.motion_to_child(&v);
        v[5] += rate;
        a = if i == 1 {
            Vector6::zeros()
        } else {
            p.motion_to_child(&a)
        };
        a[0] += v[1] * rate;
        a[1] -= v[0] * rate;
        a[3] += v[4] * rate;
        a[4] -= v[3] * rate;
        water = p.rotation.tr_mul(&water);
        water_accel = p.rotation.tr_mul(&water_accel);
        gravity = p.rotation.tr_mul(&gravity);

        let link = &model.links[i - 1];
        // Weight, buoyancy and the Froude-Krylov force at the link's centre.
        let net_weight =
            gravity * (link.mass_kg - rho * link.volume_m3) + water_accel * (rho * link.volume_m3);
        let cylinder = StripCylinder {
            flow: &model.flow,
            axis: link.axis,
            length_m: link.length_m,
            radius_m: link.radius_m,
            strips: model.strips_per_link,
            density_kg_m3: rho,
            kinematic_viscosity_m2_s: model.water.kinematic_viscosity_m2_s,
        };
        let (hydro, rate) = cylinder.load(&v, &water, x[index::PHASE + i - 1]);
        phase_rate[i - 1] = rate;
        let mut external = join(&net_weight, &link.centre_m().cross(&net_weight)) + hydro;
        if i == LINKS {
            if let Some(p) = env.payload {
                let net =
                    gravity * (p.mass_kg - rho * p.volume_m3) + water_accel * (rho * p.volume_m3);
                let v_point = lin(&v) + ang(&v).cross(&p.position_m) - water;
                let drag = -p.drag_factor * v_point.norm() * v_point;
                let total = net + drag;
                external += join(&total, &p.position_m.cross(&total));
            }
        }
        force[i] = inertial_force(
            model.body_inertia(i, env.payload),
            &v,
            Some(&a),
            &water,
            &water_accel,
        ) - external;
    }

    let mut b = Vector9::zeros();
    for i in (1..=LINKS).rev() {
        b[5 + i] = force[i][5];
        let down = placements[i - 1].force_to_parent(&force[i]);
        force[i - 1] += down;
    }
    b.fixed_rows_mut::<6>(0).copy_from(&force[0]);
    (b, phase_rate)
}

/// One pass of the dynamics at `x` for `u_q`: transforms, `M`, `b`, one factorisation
/// and the solve. `None` when `M` is not positive definite.
#[inline(always)]
fn stage(model: &AuvmsModel, x: &StateVector, u_q: &Vector9, env: &Environment) -> Option<Stage> {
    let attitude = attitude_of(x);
    let r = attitude.rotation();
    let placements = model.placements(&[x[index::JOINT], x[index::JOINT + 1], x[index::JOINT + 2]]);
    let m = model.mass_matrix_quasi(&placements, env.payload);
    let (b, phase_rate) = newton_euler(model, &r, &placements, x, env);
    let t_theta = attitude.rate_transform();
    let u_lin = Vector3::new(u_q[0], u_q[1], u_q[2]);
    let u_ang = Vector3::new(u_q[3], u_q[4], u_q[5]);
    let mut tau = *u_q;
    tau.fixed_rows_mut::<3>(0).copy_from(&r.tr_mul(&u_lin));
    tau.fixed_rows_mut::<3>(3)
        .copy_from(&t_theta.tr_mul(&u_ang));
    let mass = MassFactor::new(&m)?;
    let zeta_dot = mass.solve(&(tau - b));

    let v = Vector3::new(x[index::NU], x[index::NU + 1], x[index::NU + 2]);
    let w = Vector3::new(x[index::NU + 3], x[index::NU + 4], x[index::NU + 5]);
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
    Some(Stage {
        rate: xd,
        zeta_dot,
        mass,
        attitude,
        body_to_ned: r,
        rate_transform: t_theta,
        euler_rates,
    })
}

/// The hull's attitude in `x`.
#[inline]
fn attitude_of(x: &StateVector) -> Attitude {
    Attitude::new(x[index::ETA + 3], x[index::ETA + 4], x[index::ETA + 5])
}

/// A state with configuration `q` and all rates zero.
pub fn state_at_rest(q: &[f64; DOF]) -> StateVector {
    let mut x = StateVector::zeros();
    for i in 0..DOF {
        x[index::ETA + i] = q[i];
    }
    x
}
