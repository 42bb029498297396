//! The dynamics against a plain, unoptimised transcription of the same equations
//! (docs/model.md, paper eq. 1): composite rigid bodies with generic 6x6 congruences, recursive
//! Newton-Euler with every body's frame composed from NED, strip loads summed strip by strip,
//! and nalgebra's own Cholesky solve. The plant's evaluation is restructured for speed; this
//! keeps it honest: `M`, `b`, `zeta'` and `q''` must agree to 1e-12 relative on random states.
// Bodies and joints are indexed in parallel arrays, as in the equations: index loops read best.
#![allow(clippy::needless_range_loop)]

use nalgebra::{Matrix6, SMatrix, SVector, Vector3, Vector6};
use plant_sim::dynamics::Dynamics;
use plant_sim::dynamics::{index, Environment, StateVector};
use plant_sim::kinematics::Attitude;
use plant_sim::model::payload::PayloadModel;
use plant_sim::model::LINKS;
use plant_sim::spatial::{ang, cross_force, cross_motion, join, lin, rot_z, Placement};
use plant_sim::AuvmsModel;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

type Matrix9 = SMatrix<f64, 9, 9>;
type Vector9 = SVector<f64, 9>;

const STATES: usize = 2000;
/// Agreement required, relative to the largest entry of the compared quantity.
const RELATIVE: f64 = 1e-12;

struct Reference<'a> {
    model: &'a AuvmsModel,
    payload: Option<&'a PayloadModel>,
}

impl Reference<'_> {
    /// `(rigid, added)` of body `i`, the payload counted with the last link.
    fn inertia(&self, i: usize) -> (Matrix6<f64>, Matrix6<f64>) {
        let m = self.model;
        let (mut rigid, mut added) = if i == 0 {
            (m.vehicle.rigid_inertia, m.vehicle.added_mass)
        } else {
            (m.links[i - 1].rigid_inertia, m.links[i - 1].added_mass)
        };
        if let (Some(p), true) = (self.payload, i == LINKS) {
            rigid += p.rigid_inertia;
            added += p.added_mass;
        }
        (rigid, added)
    }

    fn placements(&self, x: &StateVector) -> [Placement; LINKS] {
        let m = self.model;
        let joint = |i: usize| x[index::JOINT + i];
        [
            Placement {
                rotation: rot_z(joint(0) + m.links[0].theta_offset_rad()),
                position: m.mount_m,
            },
            m.links[0].child_placement(joint(1), m.links[1].theta_offset_rad()),
            m.links[1].child_placement(joint(2), m.links[2].theta_offset_rad()),
        ]
    }

    fn mass_matrix(&self, x: &StateVector) -> Matrix9 {
        let placements = self.placements(x);
        let mut composite = [0, 1, 2, 3].map(|i| {
            let (r, a) = self.inertia(i);
            r + a
        });
        for i in (1..=LINKS).rev() {
            let xm = placements[i - 1].motion_matrix();
            let up = xm.transpose() * composite[i] * xm;
            composite[i - 1] += up;
        }
        let mut m = Matrix9::zeros();
        m.fixed_view_mut::<6, 6>(0, 0).copy_from(&composite[0]);
        for i in 1..=LINKS {
            let mut f: Vector6<f64> = composite[i].column(5).into_owned();
            let col = 5 + i;
            m[(col, col)] = f[5];
            for j in (1..=i).rev() {
                f = placements[j - 1].motion_matrix().transpose() * f;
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

    fn strip_load(
        &self,
        link: usize,
        velocity: &Vector6<f64>,
        water: &Vector3<f64>,
        phase: f64,
    ) -> (Vector6<f64>, f64) {
        let m = self.model;
        let l = &m.links[link];
        let rho = m.water.density_kg_m3;
        let diameter = 2.0 * l.radius_m;
        let n = m.strips_per_link;
        let dx = l.length_m / n as f64;
        let (mut force, mut moment) = (Vector3::zeros(), Vector3::zeros());
        for k in 0..n {
            let s = (k as f64 + 0.5) * dx;
            let v = lin(velocity) + ang(velocity).cross(&(l.axis * s)) - water;
            let v_n = v - l.axis * l.axis.dot(&v);
            let speed = v_n.norm();
            if speed == 0.0 {
                continue;
            }
            let c = m
                .flow
                .coefficients(speed * diameter / m.water.kinematic_viscosity_m2_s);
            let q = 0.5 * rho * diameter * dx * speed;
            let f = -q * c.drag * v_n + q * c.lift * phase.sin() * l.axis.cross(&v_n);
            force += f;
            moment += (l.axis * s).cross(&f);
        }
        let s = 0.5 * l.length_m;
        let v = lin(velocity) + ang(velocity).cross(&(l.axis * s)) - water;
        let mid = (v - l.axis * l.axis.dot(&v)).norm();
        let st = m
            .flow
            .coefficients(mid * diameter / m.water.kinematic_viscosity_m2_s)
            .strouhal;
        (
            join(&force, &moment),
            std::f64::consts::TAU * st * mid / diameter,
        )
    }

    fn bias(&self, x: &StateVector, current_ned: &Vector3<f64>) -> (Vector9, Vector3<f64>) {
        let m = self.model;
        let placements = self.placements(x);
        let attitude = Attitude::new(x[index::ETA + 3], x[index::ETA + 4], x[index::ETA + 5]);
        let mut to_ned = [attitude.rotation(); LINKS + 1];
        for i in 0..LINKS {
            to_ned[i + 1] = to_ned[i] * placements[i].rotation;
        }
        let rho = m.water.density_kg_m3;
        let gravity_ned = Vector3::new(0.0, 0.0, m.water.gravity_m_s2);
        let mut velocity = [Vector6::zeros(); LINKS + 1];
        let mut accel = [Vector6::zeros(); LINKS + 1];
        velocity[0] = x.fixed_rows::<6>(index::NU).into_owned();
        for i in 1..=LINKS {
            let s = Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, x[index::JOINT_RATE + i - 1]);
            let xm = placements[i - 1].motion_matrix();
            velocity[i] = xm * velocity[i - 1] + s;
            accel[i] = xm * accel[i - 1] + cross_motion(&velocity[i], &s);
        }
        let mut phase_rate = Vector3::zeros();
        let mut force = [Vector6::zeros(); LINKS + 1];
        for i in 0..=LINKS {
            let (rigid, added) = self.inertia(i);
            let water = to_ned[i].transpose() * current_ned;
            let gravity = to_ned[i].transpose() * gravity_ned;
            let v = velocity[i];
            let v_r = v - join(&water, &Vector3::zeros());
            let a_c = join(&(-ang(&v).cross(&water)), &Vector3::zeros());
            let mut f = rigid * accel[i]
                + cross_force(&v, &(rigid * v))
                + added * (accel[i] - a_c)
                + cross_force(&v_r, &(added * v_r));
            if i == 0 {
                let veh = &m.vehicle;
                let weight = gravity * veh.mass_kg;
                let buoyancy = -gravity * (rho * veh.displaced_volume_m3);
                f -= join(
                    &(weight + buoyancy),
                    &veh.center_of_buoyancy_m.cross(&buoyancy),
                );
                for k in 0..6 {
                    let d =
                        -(veh.linear_damping[k] + veh.quadratic_damping[k] * v_r[k].abs()) * v_r[k];
                    f[k] -= d;
                }
            } else {
                let link = &m.links[i - 1];
                let net = gravity * (link.mass_kg - rho * link.volume_m3);
                f -= join(&net, &link.centre_m().cross(&net));
                let (hydro, rate) = self.strip_load(i - 1, &v, &water, x[index::PHASE + i - 1]);
                f -= hydro;
                phase_rate[i - 1] = rate;
                if let (Some(p), true) = (self.payload, i == LINKS) {
                    let net = gravity * (p.mass_kg - rho * p.volume_m3);
                    let v_point = lin(&v) + ang(&v).cross(&p.position_m) - water;
                    let total = net - p.drag_factor * v_point.norm() * v_point;
                    f -= join(&total, &p.position_m.cross(&total));
                }
            }
            force[i] = f;
        }
        let mut b = Vector9::zeros();
        for i in (1..=LINKS).rev() {
            b[5 + i] = force[i][5];
            let down = placements[i - 1].motion_matrix().transpose() * force[i];
            force[i - 1] += down;
        }
        b.fixed_rows_mut::<6>(0).copy_from(&force[0]);
        (b, phase_rate)
    }

    /// `(zeta', q'')` for the input `u_q` in q-coordinates.
    fn accelerations(
        &self,
        x: &StateVector,
        u_q: &Vector9,
        current_ned: &Vector3<f64>,
    ) -> (Vector9, Vector9) {
        let attitude = Attitude::new(x[index::ETA + 3], x[index::ETA + 4], x[index::ETA + 5]);
        let r = attitude.rotation();
        let t = attitude.rate_transform();
        let mut t_full = Matrix9::identity();
        t_full.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
        t_full.fixed_view_mut::<3, 3>(3, 3).copy_from(&t);
        let (b, _) = self.bias(x, current_ned);
        let zeta_dot = self
            .mass_matrix(x)
            .cholesky()
            .unwrap()
            .solve(&(t_full.transpose() * u_q - b));
        let v = Vector3::new(x[index::NU], x[index::NU + 1], x[index::NU + 2]);
        let w = Vector3::new(x[index::NU + 3], x[index::NU + 4], x[index::NU + 5]);
        let euler_rates = t * w;
        let t_dot = attitude.rate_transform_derivative(&euler_rates);
        let mut qdd = t_full * zeta_dot;
        let extra_lin = r * w.cross(&v);
        let extra_ang = t_dot * w;
        for k in 0..3 {
            qdd[k] += extra_lin[k];
            qdd[3 + k] += extra_ang[k];
        }
        (zeta_dot, qdd)
    }
}

fn max_abs<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> f64 {
    m.abs().max()
}

#[test]
fn mass_matrix_bias_and_accelerations_match_the_plain_reference_on_random_states() {
    let params = plant_sim::default_model();
    let model = AuvmsModel::new(&params);
    let payload = model.payload(3.25, 2700.0);
    // Seeded, so the states are the same on every run.
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0xD1_5EA5E);
    let pi = std::f64::consts::PI;
    let (mut worst_m, mut worst_b, mut worst_zd, mut worst_qdd) =
        (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64);
    for n in 0..STATES {
        let mut x = StateVector::zeros();
        for k in 0..3 {
            x[index::ETA + k] = rng.random_range(-20.0..20.0);
            x[index::ETA + 3 + k] = rng.random_range(-pi..pi);
            x[index::JOINT + k] = rng.random_range(-pi..pi);
            x[index::PHASE + k] = rng.random_range(-10.0..10.0);
        }
        x[index::ETA + 4] = rng.random_range(-1.3..1.3);
        // Every fourth state fast enough for the links' strips to reach the critical and
        // transcritical Reynolds numbers.
        let speed = if n % 4 == 0 { 12.0 } else { 1.5 };
        for k in 0..6 {
            x[index::NU + k] = rng.random_range(-speed..speed);
        }
        for k in 0..3 {
            x[index::JOINT_RATE + k] = rng.random_range(-2.0 * speed..2.0 * speed);
        }
        let current = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-0.3..0.3),
        );
        let u = Vector9::from_fn(|_, _| rng.random_range(-100.0..100.0));
        let held = (n % 2 == 1).then_some(&payload);
        let env = Environment {
            current_ned_m_s: current,
            current_accel_ned_m_s2: nalgebra::Vector3::zeros(),
            payload: held,
        };
        let reference = Reference {
            model: &model,
            payload: held,
        };

        let frames = model.frames_of(&x);
        let m = model.mass_matrix_quasi(&frames.placements, held);
        let m_ref = reference.mass_matrix(&x);
        worst_m = worst_m.max(max_abs(&(m - m_ref)) / max_abs(&m_ref));

        let (b, phase_rate) = model.bias(&frames, &x, &env);
        let (b_ref, phase_rate_ref) = reference.bias(&x, &current);
        worst_b = worst_b.max(max_abs(&(b - b_ref)) / max_abs(&b_ref));
        let phase_error = max_abs(&(phase_rate - phase_rate_ref)) / max_abs(&phase_rate_ref);
        assert!(
            phase_error < RELATIVE,
            "state {n}: phase rate {phase_error}"
        );

        let evaluation = model.evaluate(&x, &u, &env).expect("finite state");
        let (zd_ref, qdd_ref) = reference.accelerations(&x, &u, &current);
        let zd = evaluation
            .state_rate
            .fixed_rows::<9>(index::NU)
            .into_owned();
        worst_zd = worst_zd.max(max_abs(&(zd - zd_ref)) / max_abs(&zd_ref));
        worst_qdd = worst_qdd.max(max_abs(&(evaluation.qdd - qdd_ref)) / max_abs(&qdd_ref));
    }
    eprintln!(
        "worst relative difference on {STATES} states: M {worst_m:.2e}, b {worst_b:.2e}, \
         zeta' {worst_zd:.2e}, q'' {worst_qdd:.2e}"
    );
    assert!(worst_m < RELATIVE, "M differs by {worst_m:e}");
    assert!(worst_b < RELATIVE, "b differs by {worst_b:e}");
    assert!(worst_zd < RELATIVE, "zeta' differs by {worst_zd:e}");
    assert!(worst_qdd < RELATIVE, "q'' differs by {worst_qdd:e}");
}
