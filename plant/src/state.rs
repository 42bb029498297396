//! The [`PlantState`] message built from a [`PlantReading`].
//!
//! The plant process publishes it over shared memory; the in-process runner builds
//! the same message with the same function, so both paths hand the controller bit-identical
//! inputs.

use ipc_types::{Header, PlantState, StateFlags};

use crate::plant::PlantReading;

/// What the message carries besides the reading.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateStamp {
    pub run_id: u64,
    pub seq: u64,
    pub publish_time_ns: u64,
    pub last_round_trip_ns: u64,
    pub last_command_age_ns: u64,
    /// [`StateFlags`] bits other than `PAYLOAD_ATTACHED` and `FAULT_INJECTED`, which come from
    /// the reading.
    pub flags: u32,
}

/// The message for `reading`.
pub fn state_message(reading: &PlantReading, stamp: &StateStamp) -> PlantState {
    let mut flags = stamp.flags;
    if reading.payload_attached {
        flags |= StateFlags::PAYLOAD_ATTACHED;
    }
    if reading.fault_injected {
        flags |= StateFlags::FAULT_INJECTED;
    }
    PlantState {
        header: Header::new::<PlantState>(stamp.run_id, stamp.seq, stamp.publish_time_ns),
        sim_time_ns: reading.time_ns,
        q: reading.q,
        qd: reading.qd,
        qdd_true: reading.qdd_true,
        disturbance_true: reading.disturbance_true,
        u_applied: reading.u_applied,
        last_round_trip_ns: stamp.last_round_trip_ns,
        last_command_age_ns: stamp.last_command_age_ns,
        flags,
        reserved: 0,
    }
}
