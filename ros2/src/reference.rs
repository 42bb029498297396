//! The references the node takes from ROS 2 and hands the controller (`--references`):
//!
//! | topic | type | accepted | becomes |
//! |---|---|---|---|
//! | `hull_reference` | geometry_msgs/PoseStamped | `frame_id` `odom` (ENU, the project's NED origin), a unit quaternion, finite | `q[0..6]`, NED m and ZYX rad |
//! | `arm_reference` | sensor_msgs/JointState | names among `arm_joint_1..3`, each once, one finite position per name | those of `q[6..9]`, rad |
//!
//! A sample is dropped and counted, as an rmw_zenoh subscriber would drop it or as the
//! controller could not use it, when it has no valid 33-byte attachment, its payload is not
//! the type's CDR, its frame is another, or a value is not finite. What passes goes to the
//! controller as an [`ExternalReference`] on `{prefix}/controller/reference`, both topics
//! merged (each message sets its own channels); the controller checks it against its bounds,
//! rate-limits its way towards it and holds it when messages stop.

use auvms_ipc::ReferencePublisher;
use ipc_types::{ExternalReference, CHANNELS};

use crate::attachment::Attachment;
use crate::frames::{self, ODOM_FRAME};
use crate::msgs::{self, JointState, PoseStamped};
use crate::topics::JOINT_NAMES;

/// The hull reference's topic, relative to the node's namespace.
pub const HULL_TOPIC: &str = "hull_reference";
/// The arm reference's topic.
pub const ARM_TOPIC: &str = "arm_reference";
/// The channels of the hull and of the arm in [`ExternalReference::channel_mask`].
pub const HULL_MASK: u32 = 0b11_1111;
pub const ARM_FIRST_CHANNEL: usize = 6;

/// Why a sample was dropped.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Dropped {
    #[error("no valid rmw_zenoh attachment (33 bytes: seq, stamp, 0x10, GID)")]
    Attachment,
    #[error("payload: {0}")]
    Cdr(String),
    #[error("frame_id {0:?}: only {ODOM_FRAME:?} (ENU) is converted")]
    Frame(String),
    #[error("a value is not finite, or the quaternion is not of unit length")]
    Values,
    #[error("joints: {0}")]
    Joints(String),
}

fn check_attachment(attachment: Option<&[u8]>) -> Result<Attachment, Dropped> {
    attachment
        .and_then(Attachment::from_bytes)
        .ok_or(Dropped::Attachment)
}

/// The hull pose `[x, y, z, phi, theta, psi]` (NED m, ZYX rad) of a `hull_reference` sample.
pub fn hull_reference(payload: &[u8], attachment: Option<&[u8]>) -> Result<[f64; 6], Dropped> {
    check_attachment(attachment)?;
    let message: PoseStamped = msgs::decode(payload).map_err(|e| Dropped::Cdr(e.to_string()))?;
    if message.header.frame_id != ODOM_FRAME {
        return Err(Dropped::Frame(message.header.frame_id));
    }
    let eta = frames::pose_from_ros(&message.pose).ok_or(Dropped::Values)?;
    if eta.iter().all(|v| v.is_finite()) {
        Ok(eta)
    } else {
        Err(Dropped::Values)
    }
}

/// The arm's joint positions (rad) of an `arm_reference` sample, and which of the three it
/// sets (bit `j` for `arm_joint_{j+1}`).
pub fn arm_reference(
    payload: &[u8],
    attachment: Option<&[u8]>,
) -> Result<([f64; 3], u32), Dropped> {
    check_attachment(attachment)?;
    let message: JointState = msgs::decode(payload).map_err(|e| Dropped::Cdr(e.to_string()))?;
    if message.name.is_empty() || message.position.len() != message.name.len() {
        return Err(Dropped::Joints(format!(
            "{} names and {} positions",
            message.name.len(),
            message.position.len()
        )));
    }
    let mut positions = [0.0; 3];
    let mut set = 0u32;
    for (name, &position) in message.name.iter().zip(&message.position) {
        let Some(j) = JOINT_NAMES.iter().position(|n| n == name) else {
            return Err(Dropped::Joints(format!(
                "{name:?} is not one of {JOINT_NAMES:?}"
            )));
        };
        if set & (1 << j) != 0 {
            return Err(Dropped::Joints(format!("{name:?} twice")));
        }
        if !position.is_finite() {
            return Err(Dropped::Values);
        }
        positions[j] = position;
        set |= 1 << j;
    }
    Ok((positions, set))
}

/// What the node did with references.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ReferenceCounts {
    /// References handed to the controller.
    pub forwarded: u64,
    /// Samples dropped (see [`Dropped`]).
    pub dropped: u64,
}

/// The merged reference handed to the controller, and the counts.
pub struct ReferenceForwarder {
    publisher: ReferencePublisher,
    /// This process's session id on the wire (never 0).
    session_id: u64,
    seq: u64,
    q: [f64; CHANNELS],
    mask: u32,
    pub counts: ReferenceCounts,
}

impl ReferenceForwarder {
    pub fn new(publisher: ReferencePublisher) -> Self {
        Self {
            publisher,
            session_id: (crate::node::unix_now_ns() as u64) | 1,
            seq: 0,
            q: [0.0; CHANNELS],
            mask: 0,
            counts: ReferenceCounts::default(),
        }
    }

    /// A `hull_reference` sample, decoded ([`hull_reference`]).
    pub fn take_hull(&mut self, decoded: Result<[f64; 6], Dropped>) {
        match decoded {
            Ok(eta) => {
                self.q[..6].copy_from_slice(&eta);
                self.mask |= HULL_MASK;
                self.publish();
            }
            Err(why) => self.dropped(HULL_TOPIC, &why),
        }
    }

    /// An `arm_reference` sample, decoded ([`arm_reference`]).
    pub fn take_arm(&mut self, decoded: Result<([f64; 3], u32), Dropped>) {
        match decoded {
            Ok((positions, set)) => {
                for (j, &position) in positions.iter().enumerate() {
                    if set & (1 << j) != 0 {
                        self.q[ARM_FIRST_CHANNEL + j] = position;
                    }
                }
                self.mask |= set << ARM_FIRST_CHANNEL;
                self.publish();
            }
            Err(why) => self.dropped(ARM_TOPIC, &why),
        }
    }

    /// Counts a dropped sample (the controller sees the count with the next reference) and
    /// names it in the log: the first ten at warn level, later ones at debug.
    fn dropped(&mut self, topic: &str, why: &Dropped) {
        self.counts.dropped += 1;
        if self.counts.dropped <= 10 {
            tracing::warn!("{topic}: sample dropped: {why}");
        } else {
            tracing::debug!("{topic}: sample dropped: {why}");
        }
    }

    fn publish(&mut self) {
        self.seq += 1;
        let now = auvms_runtime::clock::monotonic_now_ns();
        let mut message = ExternalReference::new(self.session_id, self.seq, now, self.q, self.mask);
        message.dropped_at_source = self.counts.dropped;
        if self.publisher.publish(&message).is_ok() {
            self.counts.forwarded += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::{Header, Pose, Time};

    fn attachment() -> [u8; crate::attachment::ATTACHMENT_LEN] {
        Attachment {
            sequence_number: 1,
            source_timestamp_ns: 2,
            gid: [7; 16],
        }
        .to_bytes()
    }

    fn pose_payload(frame_id: &str, pose: Pose) -> Vec<u8> {
        let message = PoseStamped {
            header: Header {
                stamp: Time::default(),
                frame_id: frame_id.to_owned(),
            },
            pose,
        };
        let mut bytes = Vec::new();
        msgs::encode(&message, &mut bytes).unwrap();
        bytes
    }

    #[test]
    fn a_hull_pose_in_odom_is_converted_to_ned() {
        let eta = [1.0, -4.5, 2.5, 0.05, -0.1, 0.7];
        let payload = pose_payload("odom", frames::pose_to_ros(&eta));
        let got = hull_reference(&payload, Some(&attachment())).unwrap();
        for (g, e) in got.iter().zip(eta) {
            assert!((g - e).abs() < 1e-12, "{got:?}");
        }
        // ENU (x east, y north, z up) = (2, 1, -3) is NED (1, 2, 3), yaw 0 in ENU east is
        // heading 90 degrees.
        let enu = Pose {
            position: msgs::Vector3 {
                x: 2.0,
                y: 1.0,
                z: -3.0,
            },
            ..Pose::default()
        };
        let got = hull_reference(&pose_payload("odom", enu), Some(&attachment())).unwrap();
        assert!((got[0] - 1.0).abs() < 1e-12 && (got[1] - 2.0).abs() < 1e-12);
        assert!((got[2] - 3.0).abs() < 1e-12);
        assert!(
            (got[5] - std::f64::consts::FRAC_PI_2).abs() < 1e-12,
            "{got:?}"
        );
    }

    #[test]
    fn bad_hull_samples_are_dropped_with_the_reason() {
        let good = pose_payload("odom", Pose::default());
        assert_eq!(hull_reference(&good, None), Err(Dropped::Attachment));
        assert_eq!(
            hull_reference(&good, Some(&attachment()[..32])),
            Err(Dropped::Attachment)
        );
        let map = pose_payload("map", Pose::default());
        assert_eq!(
            hull_reference(&map, Some(&attachment())),
            Err(Dropped::Frame("map".to_owned()))
        );
        let mut nan = Pose::default();
        nan.position.x = f64::NAN;
        let nan = pose_payload("odom", nan);
        assert_eq!(
            hull_reference(&nan, Some(&attachment())),
            Err(Dropped::Values)
        );
        let mut long = Pose::default();
        long.orientation.w = 3.0;
        let long = pose_payload("odom", long);
        assert_eq!(
            hull_reference(&long, Some(&attachment())),
            Err(Dropped::Values)
        );
        assert!(matches!(
            hull_reference(&good[..20], Some(&attachment())),
            Err(Dropped::Cdr(_))
        ));
    }

    fn joints(names: &[&str], position: Vec<f64>) -> Vec<u8> {
        let message = JointState {
            name: names.iter().map(|n| (*n).to_owned()).collect(),
            position,
            ..JointState::default()
        };
        let mut bytes = Vec::new();
        msgs::encode(&message, &mut bytes).unwrap();
        bytes
    }

    #[test]
    fn arm_references_set_the_joints_they_name() {
        let payload = joints(&["arm_joint_3", "arm_joint_1"], vec![0.3, -0.1]);
        assert_eq!(
            arm_reference(&payload, Some(&attachment())),
            Ok(([-0.1, 0.0, 0.3], 0b101))
        );
        for bad in [
            joints(&["elbow"], vec![0.1]),
            joints(&["arm_joint_1", "arm_joint_1"], vec![0.1, 0.2]),
            joints(&["arm_joint_1"], vec![]),
            joints(&[], vec![]),
        ] {
            assert!(matches!(
                arm_reference(&bad, Some(&attachment())),
                Err(Dropped::Joints(_))
            ));
        }
        let nan = joints(&["arm_joint_2"], vec![f64::INFINITY]);
        assert_eq!(
            arm_reference(&nan, Some(&attachment())),
            Err(Dropped::Values)
        );
        assert_eq!(arm_reference(&payload, None), Err(Dropped::Attachment));
    }
}
