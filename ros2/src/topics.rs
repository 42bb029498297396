//! What the node publishes, built from the controller's telemetry (the measurement it used, the
//! command it published, its law, mode and timing):
//!
//! | topic | type | from the telemetry |
//! |---|---|---|
//! | `joint_states` | sensor_msgs/JointState | arm `q[6..9]`, `q'[6..9]`, effort `u[6..9]` (rad, rad/s, N m) |
//! | `odom` | nav_msgs/Odometry | hull pose `q[0..6]` in `odom` (ENU), twist from `q'[0..6]` in `base_link` (FLU) |
//! | `wrench` | geometry_msgs/WrenchStamped | the commanded hull force `u[0..6]` in `base_link` |
//! | `status` | diagnostic_msgs/DiagnosticArray | law, mode, missed deadlines, stale ticks, SAFE entries, law switches |

use ipc_types::{CommandMode, LawId, Telemetry};

use crate::frames::{self, BASE_FRAME};
use crate::hil::{self, hull};
use crate::msgs::{
    DiagnosticArray, DiagnosticStatus, Header, JointState, KeyValue, Odometry, Time, WrenchStamped,
};

/// The arm's joints, in channel order 6, 7, 8.
pub const JOINT_NAMES: [&str; 3] = ["arm_joint_1", "arm_joint_2", "arm_joint_3"];
/// The status entry's name.
pub const STATUS_NAME: &str = "auvms: controller";

fn header(stamp: Time, frame_id: &str) -> Header {
    Header {
        stamp,
        frame_id: frame_id.to_owned(),
    }
}

/// Counts the controller's entries into SAFE over the telemetry it sees, per run.
#[derive(Debug, Default, Clone, Copy)]
pub struct SafeEntries {
    run_id: u64,
    was_safe: bool,
    pub count: u64,
}

impl SafeEntries {
    /// Takes the next telemetry sample (every one, not only those published).
    pub fn note(&mut self, t: &Telemetry) {
        if t.header.run_id != self.run_id {
            *self = Self {
                run_id: t.header.run_id,
                ..Self::default()
            };
        }
        let safe = t.mode == CommandMode::Safe as u32;
        if safe && !self.was_safe {
            self.count += 1;
        }
        self.was_safe = safe;
    }
}

pub fn joint_states(t: &Telemetry, stamp: Time) -> JointState {
    hil::joint_states(&t.q, &t.qd, &t.u, stamp)
}

pub fn odometry(t: &Telemetry, stamp: Time) -> Odometry {
    hil::odometry(&t.q, &t.qd, stamp)
}

/// The commanded hull wrench; `None` at the Euler singularity.
pub fn wrench(t: &Telemetry, stamp: Time) -> Option<WrenchStamped> {
    Some(WrenchStamped {
        header: header(stamp, BASE_FRAME),
        wrench: frames::wrench_to_ros(&hull(&t.q), &hull(&t.u))?,
    })
}

pub fn status(
    t: &Telemetry,
    safe: &SafeEntries,
    stamp: Time,
    hardware_id: &str,
) -> DiagnosticArray {
    let law = LawId::from_u32(t.law).map_or("unknown", LawId::name);
    let level = match CommandMode::from_u32(t.mode) {
        Some(CommandMode::Normal) => DiagnosticStatus::OK,
        // Riding through a stall on the observers' prediction: working, but not on fresh states.
        Some(CommandMode::Degraded) => DiagnosticStatus::WARN,
        Some(CommandMode::Safe) | None => DiagnosticStatus::ERROR,
    };
    let mode = CommandMode::name_of(t.mode);
    let pairs = [
        ("law", law.to_owned()),
        ("mode", mode.to_owned()),
        ("missed_deadlines", t.timing.missed_deadlines.to_string()),
        ("stale_ticks", t.timing.stale_ticks.to_string()),
        ("safe_entries", safe.count.to_string()),
        ("law_switches", t.law_switches.to_string()),
        ("run_id", t.header.run_id.to_string()),
        ("tick", t.header.seq.to_string()),
    ];
    DiagnosticArray {
        header: header(stamp, ""),
        status: vec![DiagnosticStatus {
            level,
            name: STATUS_NAME.to_owned(),
            message: format!("{law} {mode}"),
            hardware_id: hardware_id.to_owned(),
            values: pairs
                .into_iter()
                .map(|(key, value)| KeyValue {
                    key: key.to_owned(),
                    value,
                })
                .collect(),
        }],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn telemetry(run_id: u64, mode: CommandMode) -> Telemetry {
        let mut t = auvms_eval::trace::blank_telemetry();
        t.header.run_id = run_id;
        t.mode = mode as u32;
        t
    }

    #[test]
    fn safe_entries_count_each_entry_once_per_run() {
        let mut entries = SafeEntries::default();
        for mode in [
            CommandMode::Normal,
            CommandMode::Safe,
            CommandMode::Safe,
            CommandMode::Normal,
            CommandMode::Safe,
        ] {
            entries.note(&telemetry(5, mode));
        }
        assert_eq!(entries.count, 2);
        entries.note(&telemetry(6, CommandMode::Normal));
        assert_eq!(entries.count, 0, "a new run starts from zero");
    }

    #[test]
    fn the_arm_and_the_status_come_from_the_telemetry() {
        let mut t = telemetry(5, CommandMode::Safe);
        t.q[6..9].copy_from_slice(&[0.1, 0.2, 0.3]);
        t.u[8] = -4.0;
        t.law = LawId::Ladrc as u32;
        t.timing.missed_deadlines = 3;
        let joints = joint_states(&t, Time::default());
        assert_eq!(joints.position, [0.1, 0.2, 0.3]);
        assert_eq!(joints.effort, [0.0, 0.0, -4.0]);
        assert_eq!(joints.name, JOINT_NAMES);
        let mut safe = SafeEntries::default();
        safe.note(&t);
        let status = &status(&t, &safe, Time::default(), "auvms/x").status[0];
        assert_eq!(status.level, DiagnosticStatus::ERROR);
        assert_eq!(status.message, "ladrc SAFE");
        let value = |k: &str| {
            status
                .values
                .iter()
                .find(|v| v.key == k)
                .unwrap()
                .value
                .clone()
        };
        assert_eq!(value("missed_deadlines"), "3");
        assert_eq!(value("safe_entries"), "1");
    }
}
