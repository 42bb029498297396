//! The [`PlantState`] message built from a [`PlantSnapshot`].
//!
//! The plant process publishes it over shared memory; the in-process runner builds
//! the same message with the same function, so both paths hand the controller bit-identical
//! inputs.

use ipc_types::{Header, PlantState, StateFlags};

use plant_sim::PlantSnapshot;

/// What the message carries besides the snapshot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateStamp {
    pub run_id: u64,
    pub seq: u64,
    pub publish_time_ns: u64,
    pub last_round_trip_ns: u64,
    pub last_command_age_ns: u64,
    /// [`StateFlags`] bits other than `PAYLOAD_ATTACHED`, which comes from the snapshot.
    pub flags: u32,
}

/// Simulated time in whole ns.
pub fn sim_time_ns(snapshot: &PlantSnapshot) -> u64 {
    (snapshot.time_s * 1e9).round() as u64
}

/// The message for `snapshot`.
pub fn state_message(snapshot: &PlantSnapshot, stamp: &StateStamp) -> PlantState {
    let mut flags = stamp.flags;
    if snapshot.payload_attached {
        flags |= StateFlags::PAYLOAD_ATTACHED;
    }
    PlantState {
        header: Header::new::<PlantState>(stamp.run_id, stamp.seq, stamp.publish_time_ns),
        sim_time_ns: sim_time_ns(snapshot),
        q: snapshot.q,
        qd: snapshot.qd,
        qdd_true: snapshot.qdd_true,
        disturbance_true: snapshot.disturbance_true,
        u_applied: snapshot.u_applied,
        last_round_trip_ns: stamp.last_round_trip_ns,
        last_command_age_ns: stamp.last_command_age_ns,
        flags,
        reserved: 0,
    }
}
