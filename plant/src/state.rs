//! The [`PlantState`] message built from a [`PlantReading`] and the plant's sensors.
//!
//! The plant process publishes it over shared memory; the in-process runner builds the same
//! message with the same function and the same [`SensorModel`] (built from the same scenario),
//! so both paths hand the controller bit-identical inputs. The reading is the true state: it
//! goes on in `q_true`, `qd_true`; `q`, `qd` and `fresh_mask` are what the sensors make of it.

use auvms_sensors::SensorModel;
use ipc_types::{Header, PlantAnnouncement, PlantState, StateFlags};

use crate::plant::PlantReading;

/// What the message carries besides the reading.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateStamp {
    pub run_id: u64,
    pub seq: u64,
    pub publish_time_ns: u64,
    pub last_round_trip_ns: u64,
    pub last_command_age_ns: u64,
    /// [`StateFlags`] bits other than `PAYLOAD_ATTACHED`, `FAULT_INJECTED` and
    /// `RATES_NOT_MEASURED`, which come from the reading and the sensors.
    pub flags: u32,
    /// What the plant serves.
    pub announced: PlantAnnouncement,
}

/// The message for `reading` at `stamp.seq`, measured by `sensors` (called once per state, in
/// order of `seq`).
pub fn state_message(
    reading: &PlantReading,
    stamp: &StateStamp,
    sensors: &mut SensorModel,
) -> PlantState {
    let mut flags = stamp.flags;
    if reading.payload_attached {
        flags |= StateFlags::PAYLOAD_ATTACHED;
    }
    if reading.fault_injected {
        flags |= StateFlags::FAULT_INJECTED;
    }
    let measured = sensors.measure(stamp.seq, &reading.q, &reading.qd);
    if !measured.rates_measured {
        flags |= StateFlags::RATES_NOT_MEASURED;
    }
    PlantState {
        header: Header::new::<PlantState>(stamp.run_id, stamp.seq, stamp.publish_time_ns),
        sim_time_ns: reading.time_ns,
        q: measured.q,
        qd: measured.qd,
        qdd_true: reading.qdd_true,
        disturbance_true: reading.disturbance_true,
        u_applied: reading.u_applied,
        last_round_trip_ns: stamp.last_round_trip_ns,
        last_command_age_ns: stamp.last_command_age_ns,
        flags,
        fresh_mask: measured.fresh_mask,
        q_true: reading.q,
        qd_true: reading.qd,
        announced: stamp.announced,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use auvms_scenario::SensorSpec;
    use ipc_types::{ALL_FRESH, CHANNELS};

    fn reading() -> PlantReading {
        PlantReading {
            time_ns: 0,
            q: std::array::from_fn(|i| 0.1 * i as f64 - 0.3),
            qd: std::array::from_fn(|i| 0.02 * i as f64),
            qdd_true: [0.0; CHANNELS],
            disturbance_true: [0.0; CHANNELS],
            u_applied: [0.0; CHANNELS],
            payload_attached: false,
            fault_injected: false,
        }
    }

    fn stamp(seq: u64) -> StateStamp {
        StateStamp {
            run_id: 1,
            seq,
            publish_time_ns: 0,
            last_round_trip_ns: 0,
            last_command_age_ns: u64::MAX,
            flags: 0,
            announced: PlantAnnouncement::default(),
        }
    }

    #[test]
    fn perfect_sensing_publishes_the_truth_as_measured_and_true() {
        let r = reading();
        let state = state_message(&r, &stamp(0), &mut SensorModel::perfect());
        assert_eq!(state.q, r.q);
        assert_eq!(state.qd, r.qd);
        assert_eq!(state.q_true, r.q);
        assert_eq!(state.qd_true, r.qd);
        assert_eq!(state.fresh_mask, ALL_FRESH);
        assert!(state.rates_measured());
    }

    #[test]
    fn the_true_state_stays_true_under_noise_and_unmeasured_rates_are_flagged() {
        let spec = SensorSpec {
            noise_std: [0.01; CHANNELS],
            rate_hz: [10.0; CHANNELS],
            rates_measured: false,
            ..SensorSpec::default()
        };
        let mut sensors = SensorModel::new(Some(&spec), 4, 1_000_000);
        let r = reading();
        let first = state_message(&r, &stamp(0), &mut sensors);
        assert_eq!(first.q_true, r.q);
        assert_ne!(first.q, r.q);
        assert_eq!(first.qd, [0.0; CHANNELS]);
        assert!(!first.rates_measured());
        assert_eq!(first.fresh_mask, ALL_FRESH);
        let second = state_message(&r, &stamp(1), &mut sensors);
        assert_eq!(second.fresh_mask, 0, "10 Hz: no channel is fresh at tick 1");
        assert_eq!(second.q, first.q, "held");
    }
}
