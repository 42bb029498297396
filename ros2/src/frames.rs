//! Frames: the project works in an earth-fixed NED frame with a body FRD frame (x forward, y
//! starboard, z down) and ZYX Euler angles; ROS 2 works in ENU and FLU (REP 103, REP 105).
//! This node publishes the hull in `odom` (ENU, with the project's NED origin) and `base_link`
//! (FLU):
//!
//! ```text
//! p_enu = W p_ned          W = [0 1 0; 1 0 0; 0 0 -1]  (swap north/east, flip down)
//! R_enu_flu = W R_ned_frd B   B = diag(1, -1, -1)      (flip starboard and down)
//! ```
//!
//! Both are proper rotations and their own inverses. Roll stays roll, pitch changes sign and
//! the ENU yaw is 90 degrees minus the NED heading.
//!
//! The project's rates and forces are in q-coordinates (earth-frame position rates, Euler-angle
//! rates, and the forces conjugate to them); ROS wants them in the body frame: `v_b = R^T p'`,
//! `omega_b = E(phi, theta) eta'`, `f_b = R^T f_q`, `tau_b = E^-T tau_q`, with the kinematic
//! matrix `E` of ZYX Euler angles (singular at theta = +-90 degrees).
//!
//! The force relations follow from the kinematics `eta' = J(eta) nu`, `J = diag(R, E^-1)`
//! (Fossen, *Handbook of Marine Craft Hydrodynamics and Motion Control*, 2011, section 2.2.1,
//! the Euler-angle transformation) and the power being the same in both coordinates,
//! `tau_q . eta' = tau_b . nu` for every motion: `tau_q = J^-T tau_b`, so
//!
//! ```text
//! f_q   = R f_b          f_b   = R^T f_q
//! tau_q = E^T tau_b      tau_b = E^-T tau_q
//! ```
//!
//! (Fossen's `tau*(eta) = J^-T(eta) tau` of the equations of motion in NED coordinates.) A
//! ROS 2 plant ([`crate::hil`]) sends the project's generalized force as a `base_link` wrench
//! with [`wrench_to_ros`]; a robot applies it with [`wrench_from_ros`], each at the attitude
//! it knows, and reads the twist back with [`twist_from_ros`].

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use crate::msgs::{self, Pose, Quaternion, Twist, Wrench};

const W: Matrix3<f64> = Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0);
const B: Matrix3<f64> = Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0);
/// `det E = cos theta`: below this the Euler angles are taken as singular.
const SINGULAR_DETERMINANT: f64 = 1e-9;

/// The frame of the pose, ENU.
pub const ODOM_FRAME: &str = "odom";
/// The hull's body frame, FLU.
pub const BASE_FRAME: &str = "base_link";

fn rotation_ned_frd(euler_rad: [f64; 3]) -> Matrix3<f64> {
    let [phi, theta, psi] = euler_rad;
    *Rotation3::from_euler_angles(phi, theta, psi).matrix()
}

/// `E(phi, theta)`: body rates from ZYX Euler-angle rates, `omega = E eta'`.
fn euler_rates_to_body(euler_rad: [f64; 3]) -> Matrix3<f64> {
    let [phi, theta, _] = euler_rad;
    let (sp, cp) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    Matrix3::new(1.0, 0.0, -st, 0.0, cp, sp * ct, 0.0, -sp, cp * ct)
}

fn vector(v: Vector3<f64>) -> msgs::Vector3 {
    msgs::Vector3 {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

/// The hull's pose `eta = [x, y, z, phi, theta, psi]` (NED m, ZYX rad) in ENU / FLU.
pub fn pose_to_ros(eta: &[f64; 6]) -> Pose {
    let p = W * Vector3::new(eta[0], eta[1], eta[2]);
    let r = W * rotation_ned_frd([eta[3], eta[4], eta[5]]) * B;
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    Pose {
        position: vector(p),
        orientation: Quaternion {
            x: q.i,
            y: q.j,
            z: q.k,
            w: q.w,
        },
    }
}

/// The inverse of [`pose_to_ros`]: `[x, y, z, phi, theta, psi]` (NED m, ZYX rad) of a pose in
/// ENU / FLU; `None` when the quaternion is not finite or far from unit length.
pub fn pose_from_ros(pose: &Pose) -> Option<[f64; 6]> {
    let o = pose.orientation;
    let q = nalgebra::Quaternion::new(o.w, o.x, o.y, o.z);
    let norm = q.norm();
    if !norm.is_finite() || (norm - 1.0).abs() > 1e-3 {
        return None;
    }
    let r = W
        * UnitQuaternion::from_quaternion(q)
            .to_rotation_matrix()
            .matrix()
        * B;
    let (phi, theta, psi) = Rotation3::from_matrix_unchecked(r).euler_angles();
    let p = W * Vector3::new(pose.position.x, pose.position.y, pose.position.z);
    Some([p.x, p.y, p.z, phi, theta, psi])
}

/// The hull's twist in `base_link` (FLU) from its q-coordinate rates `eta'` at pose `eta`.
pub fn twist_to_ros(eta: &[f64; 6], eta_rate: &[f64; 6]) -> Twist {
    let euler = [eta[3], eta[4], eta[5]];
    let r = rotation_ned_frd(euler);
    let v = r.transpose() * Vector3::new(eta_rate[0], eta_rate[1], eta_rate[2]);
    let w = euler_rates_to_body(euler) * Vector3::new(eta_rate[3], eta_rate[4], eta_rate[5]);
    Twist {
        linear: vector(B * v),
        angular: vector(B * w),
    }
}

/// The hull's generalized force `tau_q` (N on the NED position, N m on the Euler angles) as a
/// wrench in `base_link` (FLU); `None` at the Euler singularity (`cos theta` near zero).
pub fn wrench_to_ros(eta: &[f64; 6], tau_q: &[f64; 6]) -> Option<Wrench> {
    let euler = [eta[3], eta[4], eta[5]];
    let f = rotation_ned_frd(euler).transpose() * Vector3::new(tau_q[0], tau_q[1], tau_q[2]);
    let e_t = euler_rates_to_body(euler).transpose();
    if e_t.determinant().abs() < SINGULAR_DETERMINANT {
        return None;
    }
    let torque = e_t
        .lu()
        .solve(&Vector3::new(tau_q[3], tau_q[4], tau_q[5]))?;
    Some(Wrench {
        force: vector(B * f),
        torque: vector(B * torque),
    })
}

/// The inverse of [`twist_to_ros`]: the q-coordinate rates `eta'` of a `base_link` (FLU) twist
/// at pose `eta`, `p' = R B v`, `euler' = E^-1 B omega`; `None` at the Euler singularity.
pub fn twist_from_ros(eta: &[f64; 6], twist: &Twist) -> Option<[f64; 6]> {
    let euler = [eta[3], eta[4], eta[5]];
    let of = |v: &msgs::Vector3| B * Vector3::new(v.x, v.y, v.z);
    let p_rate = rotation_ned_frd(euler) * of(&twist.linear);
    let e = euler_rates_to_body(euler);
    if e.determinant().abs() < SINGULAR_DETERMINANT {
        return None;
    }
    let euler_rate = e.lu().solve(&of(&twist.angular))?;
    Some([
        p_rate.x,
        p_rate.y,
        p_rate.z,
        euler_rate.x,
        euler_rate.y,
        euler_rate.z,
    ])
}

/// The inverse of [`wrench_to_ros`]: the generalized force `tau_q` (N on the NED position,
/// N m on the Euler angles) of a `base_link` (FLU) wrench at pose `eta`, `f_q = R B f`,
/// `tau_q = E^T B tau` (defined at every attitude: `E^T` needs no inverse).
pub fn wrench_from_ros(eta: &[f64; 6], wrench: &Wrench) -> [f64; 6] {
    let euler = [eta[3], eta[4], eta[5]];
    let of = |v: &msgs::Vector3| B * Vector3::new(v.x, v.y, v.z);
    let f = rotation_ned_frd(euler) * of(&wrench.force);
    let tau = euler_rates_to_body(euler).transpose() * of(&wrench.torque);
    [f.x, f.y, f.z, tau.x, tau.y, tau.z]
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn north_east_down_becomes_east_north_up() {
        let pose = pose_to_ros(&[1.0, 2.0, 3.0, 0.0, 0.0, 0.0]);
        assert_eq!(
            (pose.position.x, pose.position.y, pose.position.z),
            (2.0, 1.0, -3.0)
        );
        // Heading north in NED is yaw +90 degrees in ENU.
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let o = pose.orientation;
        assert!(close(o.x, 0.0) && close(o.y, 0.0), "{o:?}");
        assert!(
            close(o.z.abs(), h) && close(o.w.abs(), h) && o.z * o.w > 0.0,
            "{o:?}"
        );
        // Heading east is yaw 0: the identity.
        let east = pose_to_ros(&[0.0, 0.0, 0.0, 0.0, 0.0, FRAC_PI_2]).orientation;
        assert!(close(east.w.abs(), 1.0), "{east:?}");
    }

    #[test]
    fn roll_stays_pitch_flips_and_yaw_is_ninety_minus_heading() {
        let (phi, theta, psi) = (0.3, -0.2, 0.7);
        let o = pose_to_ros(&[0.0, 0.0, 0.0, phi, theta, psi]).orientation;
        let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(o.w, o.x, o.y, o.z));
        let (roll, pitch, yaw) = q.euler_angles();
        assert!(close(roll, phi) && close(pitch, -theta) && close(yaw, FRAC_PI_2 - psi));
    }

    #[test]
    fn a_pose_round_trips_through_ros() {
        let eta = [1.5, -2.0, 4.25, 0.1, -0.4, 2.9];
        let back = pose_from_ros(&pose_to_ros(&eta)).unwrap();
        for (a, b) in eta.iter().zip(back) {
            assert!((a - b).abs() < 1e-12, "{eta:?} -> {back:?}");
        }
        let mut bad = pose_to_ros(&eta);
        bad.orientation.w = f64::NAN;
        assert_eq!(pose_from_ros(&bad), None);
        bad.orientation = Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 2.0,
        };
        assert_eq!(pose_from_ros(&bad), None);
    }

    #[test]
    fn rates_and_forces_go_to_the_body_frame() {
        // Heading east (psi = 90 deg), moving east at 1 m/s, sinking at 0.5 m/s, turning to
        // starboard: forward 1, up -0.5, yaw rate negative in FLU.
        let eta = [0.0, 0.0, 0.0, 0.0, 0.0, FRAC_PI_2];
        let t = twist_to_ros(&eta, &[0.0, 1.0, 0.5, 0.0, 0.0, 0.2]);
        assert!(close(t.linear.x, 1.0) && close(t.linear.y, 0.0) && close(t.linear.z, -0.5));
        assert!(close(t.angular.z, -0.2) && close(t.angular.x, 0.0));
        // A push east is a push forward; a heading moment is a yaw moment, sign flipped.
        let w = wrench_to_ros(&eta, &[0.0, 10.0, 0.0, 0.0, 0.0, 3.0]).unwrap();
        assert!(close(w.force.x, 10.0) && close(w.force.y, 0.0));
        assert!(close(w.torque.z, -3.0));
        // Power is frame-free: tau_q . eta' equals wrench . twist.
        let eta = [0.0, 0.0, 0.0, 0.2, 0.3, -1.0];
        let rate = [0.3, -0.1, 0.2, 0.05, -0.02, 0.1];
        let tau = [5.0, -2.0, 1.0, 0.5, 0.7, -0.3];
        let (t, w) = (
            twist_to_ros(&eta, &rate),
            wrench_to_ros(&eta, &tau).unwrap(),
        );
        let body = w.force.x * t.linear.x
            + w.force.y * t.linear.y
            + w.force.z * t.linear.z
            + w.torque.x * t.angular.x
            + w.torque.y * t.angular.y
            + w.torque.z * t.angular.z;
        let q: f64 = tau.iter().zip(rate).map(|(a, b)| a * b).sum();
        assert!((body - q).abs() < 1e-12, "{body} vs {q}");
        assert_eq!(
            wrench_to_ros(&[0.0, 0.0, 0.0, 0.0, FRAC_PI_2, 0.0], &tau),
            None
        );
    }

    /// Poses over every quadrant of roll and heading and pitch up to 80 degrees.
    fn poses() -> Vec<[f64; 6]> {
        let mut out = Vec::new();
        for phi in [-2.8, -0.4, 0.0, 0.3, 1.9] {
            for theta in [-1.4, -0.5, 0.0, 0.2, 1.2] {
                for psi in [-3.0, -1.0, 0.0, 0.7, 2.9] {
                    out.push([1.5, -2.0, 4.25, phi, theta, psi]);
                }
            }
        }
        out
    }

    fn assert_round_trip(a: &[f64; 6], b: &[f64; 6], what: &str) {
        for i in 0..6 {
            let tolerance = 1e-12 * (1.0 + a[i].abs());
            assert!((a[i] - b[i]).abs() <= tolerance, "{what}: {a:?} -> {b:?}");
        }
    }

    #[test]
    fn a_generalized_force_round_trips_through_the_body_wrench() {
        let tau = [5.0, -2.0, 1.0, 0.5, 0.7, -0.3];
        for eta in poses() {
            let wrench = wrench_to_ros(&eta, &tau).unwrap();
            assert_round_trip(&tau, &wrench_from_ros(&eta, &wrench), "tau_q");
            // And the other way: a body wrench through q-coordinates.
            let back = wrench_to_ros(&eta, &wrench_from_ros(&eta, &wrench)).unwrap();
            let flat = |w: &Wrench| {
                [
                    w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z,
                ]
            };
            assert_round_trip(&flat(&wrench), &flat(&back), "wrench");
        }
    }

    #[test]
    fn rates_round_trip_through_the_body_twist() {
        let rate = [0.3, -0.1, 0.2, 0.05, -0.02, 0.1];
        for eta in poses() {
            let twist = twist_to_ros(&eta, &rate);
            assert_round_trip(&rate, &twist_from_ros(&eta, &twist).unwrap(), "eta'");
        }
        let singular = [0.0, 0.0, 0.0, 0.0, FRAC_PI_2, 0.0];
        assert_eq!(twist_from_ros(&singular, &Twist::default()), None);
    }

    #[test]
    fn the_robot_side_force_keeps_the_power_frame_free() {
        // tau_q . eta' = wrench . twist with the wrench and twist as a robot has them.
        let eta = [0.0, 0.0, 0.0, -0.3, 0.6, 2.0];
        let wrench = Wrench {
            force: msgs::Vector3 {
                x: 3.0,
                y: -1.0,
                z: 2.0,
            },
            torque: msgs::Vector3 {
                x: 0.2,
                y: 0.4,
                z: -0.6,
            },
        };
        let twist = Twist {
            linear: msgs::Vector3 {
                x: 0.5,
                y: 0.1,
                z: -0.2,
            },
            angular: msgs::Vector3 {
                x: 0.03,
                y: -0.01,
                z: 0.07,
            },
        };
        let tau = wrench_from_ros(&eta, &wrench);
        let rate = twist_from_ros(&eta, &twist).unwrap();
        let q: f64 = tau.iter().zip(rate).map(|(a, b)| a * b).sum();
        let body = wrench.force.x * twist.linear.x
            + wrench.force.y * twist.linear.y
            + wrench.force.z * twist.linear.z
            + wrench.torque.x * twist.angular.x
            + wrench.torque.y * twist.angular.y
            + wrench.torque.z * twist.angular.z;
        assert!((body - q).abs() < 1e-12, "{body} vs {q}");
    }
}
