//! The ROS 2 messages this node publishes and reads, as serde types whose field order is the
//! `.msg` definitions' (Jazzy), and their CDR payload: the encapsulation header `00 01 00 00`
//! (CDR, little-endian) and then XCDR1 little-endian, written and read by `cdr-encoding`
//! (alignment counted from the first byte after the header, as the spec has it).
//!
//! The type hashes are REP 2011's RIHS01 of each type's Jazzy definition; the tests compare them
//! with those the Python `rosbags` package computes from its own bundled definitions.

use serde::{Deserialize, Serialize};

use crate::names::TypeInfo;
use crate::Ros2Error;

pub const JOINT_STATE: TypeInfo = TypeInfo {
    ros_name: "sensor_msgs/msg/JointState",
    dds_name: "sensor_msgs::msg::dds_::JointState_",
    hash: "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e",
};
pub const ODOMETRY: TypeInfo = TypeInfo {
    ros_name: "nav_msgs/msg/Odometry",
    dds_name: "nav_msgs::msg::dds_::Odometry_",
    hash: "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0",
};
pub const WRENCH_STAMPED: TypeInfo = TypeInfo {
    ros_name: "geometry_msgs/msg/WrenchStamped",
    dds_name: "geometry_msgs::msg::dds_::WrenchStamped_",
    hash: "RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77",
};
pub const POSE_STAMPED: TypeInfo = TypeInfo {
    ros_name: "geometry_msgs/msg/PoseStamped",
    dds_name: "geometry_msgs::msg::dds_::PoseStamped_",
    hash: "RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8",
};
pub const DIAGNOSTIC_ARRAY: TypeInfo = TypeInfo {
    ros_name: "diagnostic_msgs/msg/DiagnosticArray",
    dds_name: "diagnostic_msgs::msg::dds_::DiagnosticArray_",
    hash: "RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e",
};

/// The CDR encapsulation header: representation CDR_LE, no options.
pub const ENCAPSULATION_CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// `builtin_interfaces/msg/Time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    /// `ns` since the Unix epoch.
    pub fn from_ns(ns: i64) -> Self {
        Self {
            sec: ns.div_euclid(1_000_000_000) as i32,
            nanosec: ns.rem_euclid(1_000_000_000) as u32,
        }
    }

    /// ns since the Unix epoch.
    pub fn as_ns(&self) -> i64 {
        i64::from(self.sec) * 1_000_000_000 + i64::from(self.nanosec)
    }
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

/// `sensor_msgs/msg/JointState`: rad, rad/s, N m.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct JointState {
    pub header: Header,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}

/// `geometry_msgs/msg/Vector3` (and `Point`, the same layout).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// `geometry_msgs/msg/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Self {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

/// `geometry_msgs/msg/Pose`: position m, orientation a unit quaternion.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    pub position: Vector3,
    pub orientation: Quaternion,
}

/// `geometry_msgs/msg/Twist`: m/s, rad/s.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist {
    pub linear: Vector3,
    pub angular: Vector3,
}

/// `geometry_msgs/msg/Wrench`: N, N m.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Wrench {
    pub force: Vector3,
    pub torque: Vector3,
}

/// A row-major 6x6 covariance, `float64[36]`: a fixed array, no length on the wire. (serde
/// derives arrays up to 32 only, hence the hand-written tuple.)
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Covariance(pub [f64; 36]);

impl Default for Covariance {
    fn default() -> Self {
        Self([0.0; 36])
    }
}

impl Serialize for Covariance {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeTuple;
        let mut tuple = serializer.serialize_tuple(36)?;
        for v in &self.0 {
            tuple.serialize_element(v)?;
        }
        tuple.end()
    }
}

impl<'de> Deserialize<'de> for Covariance {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Visit;
        impl<'de> serde::de::Visitor<'de> for Visit {
            type Value = Covariance;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("36 float64")
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<Covariance, A::Error> {
                let mut out = [0.0; 36];
                for (i, v) in out.iter_mut().enumerate() {
                    *v = seq
                        .next_element()?
                        .ok_or_else(|| serde::de::Error::invalid_length(i, &self))?;
                }
                Ok(Covariance(out))
            }
        }
        deserializer.deserialize_tuple(36, Visit)
    }
}

/// `geometry_msgs/msg/PoseWithCovariance`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    pub pose: Pose,
    pub covariance: Covariance,
}

/// `geometry_msgs/msg/TwistWithCovariance`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    pub twist: Twist,
    pub covariance: Covariance,
}

/// `nav_msgs/msg/Odometry`: the pose in `header.frame_id`, the twist in `child_frame_id`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Odometry {
    pub header: Header,
    pub child_frame_id: String,
    pub pose: PoseWithCovariance,
    pub twist: TwistWithCovariance,
}

/// `geometry_msgs/msg/WrenchStamped`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct WrenchStamped {
    pub header: Header,
    pub wrench: Wrench,
}

/// `geometry_msgs/msg/PoseStamped`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PoseStamped {
    pub header: Header,
    pub pose: Pose,
}

/// `diagnostic_msgs/msg/KeyValue`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct KeyValue {
    pub key: String,
    pub value: String,
}

/// `diagnostic_msgs/msg/DiagnosticStatus`; `level` is one of the `DiagnosticStatus` levels.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    pub level: u8,
    pub name: String,
    pub message: String,
    pub hardware_id: String,
    pub values: Vec<KeyValue>,
}

impl DiagnosticStatus {
    pub const OK: u8 = 0;
    pub const WARN: u8 = 1;
    pub const ERROR: u8 = 2;
}

/// `diagnostic_msgs/msg/DiagnosticArray`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct DiagnosticArray {
    pub header: Header,
    pub status: Vec<DiagnosticStatus>,
}

/// `message` as a ROS 2 payload, into `out` (cleared first; its capacity is reused).
pub fn encode<T: Serialize>(message: &T, out: &mut Vec<u8>) -> Result<(), Ros2Error> {
    out.clear();
    out.extend_from_slice(&ENCAPSULATION_CDR_LE);
    cdr_encoding::to_writer::<T, byteorder::LittleEndian, _>(&mut *out, message)
        .map_err(|e| Ros2Error::Cdr(e.to_string()))
}

/// A ROS 2 payload as `T`: the little-endian CDR header, then the whole message.
pub fn decode<T: serde::de::DeserializeOwned>(payload: &[u8]) -> Result<T, Ros2Error> {
    let Some((header, body)) = payload.split_first_chunk::<4>() else {
        return Err(Ros2Error::Cdr(format!(
            "{} bytes: no encapsulation header",
            payload.len()
        )));
    };
    if *header != ENCAPSULATION_CDR_LE {
        return Err(Ros2Error::Cdr(format!(
            "encapsulation {header:02x?}, expected {ENCAPSULATION_CDR_LE:02x?} (CDR little-endian)"
        )));
    }
    let (message, used) = cdr_encoding::from_bytes::<T, byteorder::LittleEndian>(body)
        .map_err(|e| Ros2Error::Cdr(e.to_string()))?;
    // XCDR1 pads a message to a multiple of 4; anything longer is not this type.
    if body.len() - used >= 4 {
        return Err(Ros2Error::Cdr(format!(
            "{} bytes left after the message",
            body.len() - used
        )));
    }
    Ok(message)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_joint_state_is_laid_out_as_xcdr1_little_endian() {
        let message = JointState {
            header: Header {
                stamp: Time { sec: 1, nanosec: 2 },
                frame_id: "ab".to_owned(),
            },
            name: vec!["j".to_owned()],
            position: vec![0.5],
            velocity: vec![],
            effort: vec![],
        };
        let mut bytes = Vec::new();
        encode(&message, &mut bytes).unwrap();
        #[rustfmt::skip]
        let expected: Vec<u8> = [
            &[0u8, 1, 0, 0][..],
            &[1, 0, 0, 0, 2, 0, 0, 0],          // stamp
            &[3, 0, 0, 0, b'a', b'b', 0],        // frame_id, NUL included
            &[0],                                // pad to 4
            &[1, 0, 0, 0, 2, 0, 0, 0, b'j', 0],  // name: one string
            &[0, 0],                             // pad to 4
            &[1, 0, 0, 0],                       // position: one float64, at 32: aligned
            &0.5f64.to_le_bytes(),
            &[0, 0, 0, 0],                       // velocity: none
            &[0, 0, 0, 0],                       // effort: none
        ]
        .concat();
        assert_eq!(bytes, expected);
        assert_eq!(decode::<JointState>(&bytes).unwrap(), message);
    }

    #[test]
    fn an_odometry_round_trips_and_a_bad_header_is_named() {
        let mut message = Odometry {
            child_frame_id: "base_link".to_owned(),
            ..Default::default()
        };
        message.pose.covariance.0[35] = 0.25;
        message.twist.twist.angular.z = -1.5;
        let mut bytes = Vec::new();
        encode(&message, &mut bytes).unwrap();
        assert_eq!(decode::<Odometry>(&bytes).unwrap(), message);
        bytes[1] = 0;
        let error = decode::<Odometry>(&bytes).unwrap_err().to_string();
        assert!(error.contains("encapsulation"), "{error}");
        assert!(decode::<PoseStamped>(&[0, 1, 0, 0, 1]).is_err());
    }

    #[test]
    fn stamps_split_into_seconds_and_nanoseconds() {
        assert_eq!(
            Time::from_ns(1_700_000_000_123_456_789),
            Time {
                sec: 1_700_000_000,
                nanosec: 123_456_789
            }
        );
    }
}
