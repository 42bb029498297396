//! The topics between a ROS 2 plant ([`crate::plant`]) and the robot it serves (a ROS 2
//! simulator or vehicle, or [`crate::robot`]), and the conversions both sides make:
//!
//! | topic | type | from | content |
//! |---|---|---|---|
//! | `odom` | nav_msgs/Odometry | robot | hull pose in `odom` (ENU), twist in `base_link` (FLU) |
//! | `joint_states` | sensor_msgs/JointState | robot | `arm_joint_1..3`: position rad, velocity rad/s, effort N m (applied) |
//! | `cmd_wrench` | geometry_msgs/WrenchStamped | plant | hull force and moment in `base_link` (FLU), N and N m |
//! | `cmd_joint_effort` | sensor_msgs/JointState | plant | `arm_joint_1..3`: effort N m only |
//!
//! A command's `header.stamp` is the stamp of the robot's state it answers (the `odom` stamp
//! of the sample the plant last read), so the robot can measure the round trip on its own
//! clock. Joint efforts travel as a `JointState` rather than a bare `Float64MultiArray`: the
//! names say which joint each effort is for, so a robot with more joints or another order
//! still gets each effort right.

use ipc_types::CHANNELS;

use crate::frames::{self, BASE_FRAME, ODOM_FRAME};
use crate::msgs::{self, Header, JointState, Odometry, Time, WrenchStamped};
use crate::topics::JOINT_NAMES;

pub const ODOM_TOPIC: &str = "odom";
pub const JOINT_STATES_TOPIC: &str = "joint_states";
pub const WRENCH_TOPIC: &str = "cmd_wrench";
pub const JOINT_EFFORT_TOPIC: &str = "cmd_joint_effort";

/// The hull's six channels of a q-coordinate vector.
pub fn hull(v: &[f64; CHANNELS]) -> [f64; 6] {
    std::array::from_fn(|i| v[i])
}

fn header(stamp: Time, frame_id: &str) -> Header {
    Header {
        stamp,
        frame_id: frame_id.to_owned(),
    }
}

/// The hull's `odom` message at `q`, `q'`.
pub fn odometry(q: &[f64; CHANNELS], qd: &[f64; CHANNELS], stamp: Time) -> Odometry {
    let mut odom = Odometry {
        header: header(stamp, ODOM_FRAME),
        child_frame_id: BASE_FRAME.to_owned(),
        ..Odometry::default()
    };
    odom.pose.pose = frames::pose_to_ros(&hull(q));
    odom.twist.twist = frames::twist_to_ros(&hull(q), &hull(qd));
    odom
}

/// The arm's `joint_states` message: positions, velocities and efforts of channels 6..9.
pub fn joint_states(
    q: &[f64; CHANNELS],
    qd: &[f64; CHANNELS],
    effort: &[f64; CHANNELS],
    stamp: Time,
) -> JointState {
    JointState {
        header: header(stamp, ""),
        name: JOINT_NAMES.iter().map(|n| (*n).to_owned()).collect(),
        position: q[6..9].to_vec(),
        velocity: qd[6..9].to_vec(),
        effort: effort[6..9].to_vec(),
    }
}

/// Why a sample was not taken.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Refused {
    #[error("payload: {0}")]
    Cdr(String),
    #[error("frames {0:?}: expected {ODOM_FRAME:?} and {BASE_FRAME:?}")]
    Frames(String),
    #[error(
        "a value is not finite, the quaternion is not of unit length, or the pitch is +-90 degrees"
    )]
    Values,
    #[error("joints: {0}")]
    Joints(String),
}

/// The hull's `q[0..6]`, `q'[0..6]` and the stamp of an `odom` payload.
pub fn hull_of_odometry(payload: &[u8]) -> Result<([f64; 6], [f64; 6], Time), Refused> {
    let odom: Odometry = msgs::decode(payload).map_err(|e| Refused::Cdr(e.to_string()))?;
    if odom.header.frame_id != ODOM_FRAME || odom.child_frame_id != BASE_FRAME {
        return Err(Refused::Frames(format!(
            "{} / {}",
            odom.header.frame_id, odom.child_frame_id
        )));
    }
    let eta = frames::pose_from_ros(&odom.pose.pose).ok_or(Refused::Values)?;
    let rate = frames::twist_from_ros(&eta, &odom.twist.twist).ok_or(Refused::Values)?;
    if eta.iter().chain(&rate).all(|v| v.is_finite()) {
        Ok((eta, rate, odom.header.stamp))
    } else {
        Err(Refused::Values)
    }
}

/// Per arm joint (channel order) the value `values` gives the joint of that name; every one of
/// `arm_joint_1..3` must be named once, with a finite value (other joints are ignored).
fn arm_values(names: &[String], values: &[f64], what: &str) -> Result<[f64; 3], Refused> {
    if values.len() != names.len() {
        return Err(Refused::Joints(format!(
            "{} names and {} {what} values",
            names.len(),
            values.len()
        )));
    }
    let mut out = [f64::NAN; 3];
    for (j, joint) in JOINT_NAMES.iter().enumerate() {
        let mut found = names.iter().zip(values).filter(|(n, _)| n == joint);
        match (found.next(), found.next()) {
            (Some((_, &v)), None) if v.is_finite() => out[j] = v,
            (Some(_), None) => return Err(Refused::Values),
            (None, _) => return Err(Refused::Joints(format!("no {what} for {joint}"))),
            (Some(_), Some(_)) => return Err(Refused::Joints(format!("{joint} twice"))),
        }
    }
    Ok(out)
}

/// The arm's positions and velocities (channels 6..9) of a `joint_states` payload.
pub fn arm_of_joint_states(payload: &[u8]) -> Result<([f64; 3], [f64; 3]), Refused> {
    let js: JointState = msgs::decode(payload).map_err(|e| Refused::Cdr(e.to_string()))?;
    Ok((
        arm_values(&js.name, &js.position, "position")?,
        arm_values(&js.name, &js.velocity, "velocity")?,
    ))
}

/// The commands answering the robot's state stamped `answers`: the hull's generalized force
/// `u[0..6]` as a `base_link` wrench at the attitude of `q` (`None` at the Euler singularity)
/// and the joint torques `u[6..9]`.
pub fn commands(
    q: &[f64; CHANNELS],
    u: &[f64; CHANNELS],
    answers: Time,
) -> (Option<WrenchStamped>, JointState) {
    let wrench = frames::wrench_to_ros(&hull(q), &hull(u)).map(|wrench| WrenchStamped {
        header: header(answers, BASE_FRAME),
        wrench,
    });
    let efforts = JointState {
        header: header(answers, ""),
        name: JOINT_NAMES.iter().map(|n| (*n).to_owned()).collect(),
        effort: u[6..9].to_vec(),
        ..JointState::default()
    };
    (wrench, efforts)
}

/// A `cmd_wrench` payload: the wrench in `base_link` and the stamp it answers.
pub fn wrench_command(payload: &[u8]) -> Result<(msgs::Wrench, Time), Refused> {
    let w: WrenchStamped = msgs::decode(payload).map_err(|e| Refused::Cdr(e.to_string()))?;
    if w.header.frame_id != BASE_FRAME {
        return Err(Refused::Frames(w.header.frame_id));
    }
    let (f, t) = (w.wrench.force, w.wrench.torque);
    if [f.x, f.y, f.z, t.x, t.y, t.z].iter().all(|v| v.is_finite()) {
        Ok((w.wrench, w.header.stamp))
    } else {
        Err(Refused::Values)
    }
}

/// A `cmd_joint_effort` payload: the arm's torques (channels 6..9) and the stamp it answers.
pub fn joint_effort_command(payload: &[u8]) -> Result<([f64; 3], Time), Refused> {
    let js: JointState = msgs::decode(payload).map_err(|e| Refused::Cdr(e.to_string()))?;
    Ok((arm_values(&js.name, &js.effort, "effort")?, js.header.stamp))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn encode<T: serde::Serialize>(message: &T) -> Vec<u8> {
        let mut bytes = Vec::new();
        msgs::encode(message, &mut bytes).unwrap();
        bytes
    }

    const Q: [f64; CHANNELS] = [1.0, -4.7, 2.9, 0.1, -0.2, 2.5, 1.0, 0.5, 0.3];
    const QD: [f64; CHANNELS] = [0.3, -0.1, 0.2, 0.05, -0.02, 0.1, 0.01, 0.02, 0.03];
    const U: [f64; CHANNELS] = [5.0, -2.0, 1.0, 0.5, 0.7, -0.3, 1.5, -2.5, 3.5];

    fn close(a: &[f64], b: &[f64]) {
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() < 1e-12, "{a:?} vs {b:?}");
        }
    }

    #[test]
    fn the_robots_state_comes_back_as_the_plants_q_and_rates() {
        let stamp = Time { sec: 3, nanosec: 4 };
        let (eta, rate, at) = hull_of_odometry(&encode(&odometry(&Q, &QD, stamp))).unwrap();
        assert_eq!(at, stamp);
        close(&eta, &Q[..6]);
        close(&rate, &QD[..6]);
        let (pos, vel) = arm_of_joint_states(&encode(&joint_states(&Q, &QD, &U, stamp))).unwrap();
        assert_eq!((pos.as_slice(), vel.as_slice()), (&Q[6..], &QD[6..]));
    }

    #[test]
    fn the_commands_come_back_as_the_generalized_force() {
        let answers = Time { sec: 9, nanosec: 1 };
        let (wrench, efforts) = commands(&Q, &U, answers);
        let (w, stamp) = wrench_command(&encode(&wrench.unwrap())).unwrap();
        assert_eq!(stamp, answers);
        close(&frames::wrench_from_ros(&hull(&Q), &w), &U[..6]);
        let (torques, stamp) = joint_effort_command(&encode(&efforts)).unwrap();
        assert_eq!((torques.as_slice(), stamp), (&U[6..], answers));
    }

    #[test]
    fn joints_are_taken_by_name_and_bad_samples_are_refused() {
        let js = JointState {
            name: ["gripper", "arm_joint_3", "arm_joint_1", "arm_joint_2"]
                .map(str::to_owned)
                .to_vec(),
            position: vec![9.0, 0.3, 0.1, 0.2],
            velocity: vec![0.0, -0.3, -0.1, -0.2],
            ..JointState::default()
        };
        assert_eq!(
            arm_of_joint_states(&encode(&js)),
            Ok(([0.1, 0.2, 0.3], [-0.1, -0.2, -0.3]))
        );
        let mut missing = js.clone();
        missing.name[1] = "elbow".to_owned();
        assert!(matches!(
            arm_of_joint_states(&encode(&missing)),
            Err(Refused::Joints(_))
        ));
        let mut nan = js.clone();
        nan.velocity[2] = f64::NAN;
        assert_eq!(arm_of_joint_states(&encode(&nan)), Err(Refused::Values));
        let mut short = js;
        short.velocity.pop();
        assert!(matches!(
            arm_of_joint_states(&encode(&short)),
            Err(Refused::Joints(_))
        ));
        let mut map = odometry(&Q, &QD, Time::default());
        map.header.frame_id = "map".to_owned();
        assert!(matches!(
            hull_of_odometry(&encode(&map)),
            Err(Refused::Frames(_))
        ));
        assert!(matches!(
            hull_of_odometry(&[0, 1, 0, 0]),
            Err(Refused::Cdr(_))
        ));
    }
}
