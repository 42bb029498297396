//! The bytes a message takes on the Zenoh link.
//!
//! **A message on the wire is its `ipc-types` struct as laid out in memory on a little-endian
//! host**: the fields in declaration order, each integer and `f64` little-endian, no padding
//! (none of the structs has any), nothing before or after. `PlantState` is 624 bytes,
//! `ControlCommand` 128, `Telemetry` 1128. Any client can decode it with a fixed format string;
//! Python's `struct` module reads the [`Header`] with `"<IIQQQ"` and a state's `q` with `"<9d"`
//! at byte 40 (after the header and `sim_time_ns`).
//!
//! The encoding is written out field by field (the [`wire_layout!`] table below), not copied
//! out of memory: no `unsafe`, the same bytes on a big-endian host, and a struct literal per
//! message, so a field added to `ipc-types` and not here fails to compile. The one thing the
//! compiler cannot check, that the table lists the fields in declaration order, is checked
//! against `offset_of!` by the tests: the wire offsets equal the in-memory offsets.
//!
//! On receipt a message is refused (and counted by the caller) when its length is not the
//! struct's size, or its [`Header`] names another protocol version or another message size.
//! The three messages have three different sizes, so `header.message_size` is also the
//! message's type: the bytes of a command on the state key are refused.

use ipc_types::{
    ActuatorCommand, ControlCommand, Header, HeaderError, PlantAnnouncement, PlantState, Telemetry,
    TickTiming,
};

/// Why received bytes are not a message of the kind expected.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum WireError {
    #[error("{kind}: {received} bytes received, a {kind} is {expected} bytes")]
    Length {
        kind: &'static str,
        expected: usize,
        received: usize,
    },
    #[error("{kind}: {source}")]
    Header {
        kind: &'static str,
        source: HeaderError,
    },
}

/// A message that crosses the link.
pub trait WireMessage: Field + Copy {
    /// The message's name in errors and logs.
    const KIND: &'static str;
    fn header(&self) -> &Header;
    fn header_mut(&mut self) -> &mut Header;
}

impl WireMessage for PlantState {
    const KIND: &'static str = "state";
    fn header(&self) -> &Header {
        &self.header
    }
    fn header_mut(&mut self) -> &mut Header {
        &mut self.header
    }
}

impl WireMessage for ControlCommand {
    const KIND: &'static str = "command";
    fn header(&self) -> &Header {
        &self.header
    }
    fn header_mut(&mut self) -> &mut Header {
        &mut self.header
    }
}

impl WireMessage for Telemetry {
    const KIND: &'static str = "telemetry";
    fn header(&self) -> &Header {
        &self.header
    }
    fn header_mut(&mut self) -> &mut Header {
        &mut self.header
    }
}

/// Writes `message` into `out` (cleared first; its capacity is reused, so a buffer kept
/// across calls is allocated once).
pub fn encode<T: WireMessage>(message: &T, out: &mut Vec<u8>) {
    out.clear();
    message.put(out);
}

/// Reads a `T` from `bytes`, checking length, protocol version and message size.
pub fn decode<T: WireMessage>(bytes: &[u8]) -> Result<T, WireError> {
    let expected = size_of::<T>();
    if bytes.len() != expected {
        return Err(WireError::Length {
            kind: T::KIND,
            expected,
            received: bytes.len(),
        });
    }
    let mut reader = Reader { rest: bytes };
    let message = T::take(&mut reader);
    message
        .header()
        .check::<T>()
        .map_err(|source| WireError::Header {
            kind: T::KIND,
            source,
        })?;
    Ok(message)
}

/// Reads fields off the front of a slice whose length the caller checked. Reading past its
/// end cannot happen for a checked length; should it, the reader yields zeros (a message that
/// the header check then refuses) rather than panic.
pub struct Reader<'a> {
    rest: &'a [u8],
}

impl Reader<'_> {
    fn chunk<const N: usize>(&mut self) -> [u8; N] {
        match self.rest.split_first_chunk::<N>() {
            Some((head, tail)) => {
                self.rest = tail;
                *head
            }
            None => {
                self.rest = &[];
                [0; N]
            }
        }
    }
}

/// One field's little-endian encoding.
pub trait Field: Sized {
    fn put(&self, out: &mut Vec<u8>);
    fn take(reader: &mut Reader<'_>) -> Self;
}

macro_rules! le_number {
    ($($ty:ty),*) => {$(
        impl Field for $ty {
            fn put(&self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
            fn take(reader: &mut Reader<'_>) -> Self {
                <$ty>::from_le_bytes(reader.chunk())
            }
        }
    )*};
}
le_number!(u32, u64, i64, f64);

impl<const N: usize> Field for [f64; N] {
    fn put(&self, out: &mut Vec<u8>) {
        for value in self {
            value.put(out);
        }
    }
    fn take(reader: &mut Reader<'_>) -> Self {
        std::array::from_fn(|_| f64::take(reader))
    }
}

impl<const N: usize> Field for [u8; N] {
    fn put(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(self);
    }
    fn take(reader: &mut Reader<'_>) -> Self {
        reader.chunk()
    }
}

/// The wire layout of a struct: its fields, in declaration order. Generates the encoding
/// (`put`), the decoding (a struct literal, whose fields Rust evaluates in the order written)
/// and, for the tests, the list of in-memory offsets and sizes in that same order.
macro_rules! wire_layout {
    ($ty:ident { $($field:ident),* $(,)? }) => {
        impl Field for $ty {
            fn put(&self, out: &mut Vec<u8>) {
                $( self.$field.put(out); )*
            }
            fn take(reader: &mut Reader<'_>) -> Self {
                Self { $( $field: Field::take(reader), )* }
            }
        }

        #[cfg(test)]
        impl layout::Listed for $ty {
            fn listed_fields() -> Vec<(&'static str, usize, usize)> {
                vec![$((
                    stringify!($field),
                    std::mem::offset_of!($ty, $field),
                    layout::size_of_field(|m: &$ty| &m.$field),
                )),*]
            }
        }
    };
}

wire_layout!(Header {
    protocol_version,
    message_size,
    run_id,
    seq,
    publish_time_ns,
});

wire_layout!(TickTiming {
    wake_latency_ns,
    compute_ns,
    state_age_ns,
    round_trip_ns,
    missed_deadlines,
    stale_ticks,
});

wire_layout!(PlantAnnouncement {
    scenario_digest,
    model_digest,
    period_ns,
    scenario_name,
});

wire_layout!(PlantState {
    header,
    sim_time_ns,
    q,
    qd,
    qdd_true,
    disturbance_true,
    u_applied,
    last_round_trip_ns,
    last_command_age_ns,
    flags,
    fresh_mask,
    q_true,
    qd_true,
    announced,
});

wire_layout!(ControlCommand {
    header,
    state_seq,
    state_publish_time_ns,
    u,
    mode,
    reserved,
    actuators,
});

wire_layout!(ActuatorCommand {
    wrench_demand,
    wrench_attained,
    thrusts_n,
    thruster_commands,
    joint_torques_n_m,
    thruster_count,
    saturation,
});

wire_layout!(Telemetry {
    header,
    state_seq,
    sim_time_ns,
    reference_pos,
    reference_vel,
    reference_acc,
    q,
    qd,
    u,
    z1,
    z2,
    z3,
    k,
    w_o,
    disturbance_true,
    timing,
    mode,
    state_flags,
    law,
    law_switches,
    fresh_mask,
    reserved,
    q_true,
    qd_true,
    thrusts_n,
    thruster_count,
    actuator_saturation,
});

#[cfg(test)]
mod layout {
    /// A struct whose wire layout is listed by [`wire_layout!`].
    pub trait Listed {
        /// (name, in-memory offset, size) of each listed field, in the order listed.
        fn listed_fields() -> Vec<(&'static str, usize, usize)>;
    }

    pub fn size_of_field<T, F>(_: fn(&T) -> &F) -> usize {
        size_of::<F>()
    }
}

#[cfg(test)]
mod tests {
    use super::layout::Listed;
    use super::*;
    use ipc_types::{CommandMode, CHANNELS, PROTOCOL_VERSION};

    const RUN_ID: u64 = 0x0102_0304_0506_0708;
    const PERIOD_NS: u64 = 1_000_000;

    /// Asserts that the fields listed for `T` follow each other without gaps from offset 0 to
    /// `size_of::<T>()`: the wire (fields one after another, in the order listed) is then the
    /// in-memory layout.
    fn assert_listed_in_memory_order<T: Listed>(name: &str) {
        let mut expected_offset = 0;
        for (field, offset, size) in T::listed_fields() {
            assert_eq!(
                offset, expected_offset,
                "{name}.{field} is at {offset} in memory, the wire puts it at {expected_offset}"
            );
            expected_offset += size;
        }
        assert_eq!(expected_offset, size_of::<T>(), "{name}: fields missing");
    }

    fn numbered<const N: usize>(base: f64) -> [f64; N] {
        std::array::from_fn(|i| base + i as f64 * 0.125)
    }

    fn state() -> PlantState {
        PlantState {
            q: numbered(1.0),
            qd: numbered(-2.0),
            qdd_true: numbered(3.5),
            disturbance_true: [f64::MIN_POSITIVE; CHANNELS],
            u_applied: numbered(100.0),
            last_round_trip_ns: 123_456,
            last_command_age_ns: u64::MAX,
            flags: 0b1010,
            fresh_mask: 0b1_0110_0101,
            q_true: numbered(7.0),
            qd_true: numbered(-8.0),
            ..PlantState::at_rest(RUN_ID, 42, PERIOD_NS, 987_654_321)
        }
    }

    fn command() -> ControlCommand {
        ControlCommand {
            header: Header::new::<ControlCommand>(RUN_ID, 41, 5),
            state_seq: 40,
            state_publish_time_ns: 4,
            u: numbered(-50.0),
            mode: CommandMode::Safe as u32,
            reserved: 0,
            actuators: ActuatorCommand {
                wrench_demand: [1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
                wrench_attained: [-1.0, -2.0, -3.0, -4.0, -5.0, -6.0],
                thrusts_n: [11.0, 12.0, 13.0, 14.0, 15.0, 16.0, 17.0, 18.0],
                thruster_commands: [-11.0, -12.0, -13.0, -14.0, -15.0, -16.0, -17.0, -18.0],
                joint_torques_n_m: [21.0, 22.0, 23.0],
                thruster_count: 8,
                saturation: ActuatorCommand::SATURATED | ActuatorCommand::AT_BOUND | 0b101,
            },
        }
    }

    fn telemetry() -> Telemetry {
        Telemetry {
            header: Header::new::<Telemetry>(RUN_ID, 9, 11),
            state_seq: 8,
            sim_time_ns: 8 * PERIOD_NS,
            reference_pos: numbered(1.0),
            reference_vel: numbered(2.0),
            reference_acc: numbered(3.0),
            q: numbered(4.0),
            qd: numbered(5.0),
            u: numbered(6.0),
            z1: numbered(7.0),
            z2: numbered(8.0),
            z3: numbered(9.0),
            k: numbered(10.0),
            w_o: numbered(11.0),
            disturbance_true: numbered(12.0),
            timing: TickTiming {
                wake_latency_ns: -3,
                compute_ns: 4,
                state_age_ns: 5,
                round_trip_ns: 6,
                missed_deadlines: 7,
                stale_ticks: 8,
            },
            mode: 0,
            state_flags: 3,
            law: 4,
            law_switches: 5,
            fresh_mask: 0b1_0000_0001,
            reserved: 0,
            q_true: numbered(13.0),
            qd_true: numbered(14.0),
            thrusts_n: [15.0, 16.0, 17.0, 18.0, 19.0, 20.0, 21.0, 22.0],
            thruster_count: 8,
            actuator_saturation: 0b11,
        }
    }

    fn encoded<T: WireMessage>(message: &T) -> Vec<u8> {
        let mut out = Vec::new();
        encode(message, &mut out);
        out
    }

    fn f64_at(bytes: &[u8], offset: usize) -> f64 {
        f64::from_le_bytes(bytes[offset..offset + 8].try_into().unwrap())
    }

    #[test]
    fn every_struct_is_listed_in_its_memory_order_without_gaps() {
        assert_listed_in_memory_order::<Header>("Header");
        assert_listed_in_memory_order::<TickTiming>("TickTiming");
        assert_listed_in_memory_order::<PlantAnnouncement>("PlantAnnouncement");
        assert_listed_in_memory_order::<PlantState>("PlantState");
        assert_listed_in_memory_order::<ControlCommand>("ControlCommand");
        assert_listed_in_memory_order::<ActuatorCommand>("ActuatorCommand");
        assert_listed_in_memory_order::<Telemetry>("Telemetry");
    }

    #[test]
    fn the_sizes_are_the_documented_ones_and_tell_the_messages_apart() {
        assert_eq!(size_of::<PlantState>(), 624);
        assert_eq!(size_of::<ControlCommand>(), 384);
        assert_eq!(size_of::<Telemetry>(), 1200);
    }

    #[test]
    fn each_message_comes_back_bit_for_bit() {
        let s = state();
        let back: PlantState = decode(&encoded(&s)).unwrap();
        assert_eq!(back.header, s.header);
        assert_eq!(back.q.map(f64::to_bits), s.q.map(f64::to_bits));
        assert_eq!(
            back.disturbance_true.map(f64::to_bits),
            s.disturbance_true.map(f64::to_bits)
        );
        assert_eq!(back, s);
        let c = command();
        assert_eq!(decode::<ControlCommand>(&encoded(&c)).unwrap(), c);
        let t = telemetry();
        assert_eq!(decode::<Telemetry>(&encoded(&t)).unwrap(), t);
    }

    #[test]
    fn a_state_reads_as_documented_header_then_sim_time_then_q_little_endian() {
        let bytes = encoded(&state());
        assert_eq!(bytes.len(), 624);
        assert_eq!(&bytes[0..4], &PROTOCOL_VERSION.to_le_bytes());
        assert_eq!(&bytes[4..8], &624_u32.to_le_bytes());
        assert_eq!(&bytes[8..16], &RUN_ID.to_le_bytes());
        assert_eq!(&bytes[16..24], &42_u64.to_le_bytes());
        assert_eq!(&bytes[32..40], &(42 * PERIOD_NS).to_le_bytes());
        assert_eq!(f64_at(&bytes, 40), 1.0);
        assert_eq!(f64_at(&bytes, 40 + 8 * 8), 2.0);
        // The fresh mask after the flags, then the true state.
        assert_eq!(&bytes[420..424], &0b1_0110_0101_u32.to_le_bytes());
        assert_eq!(f64_at(&bytes, 424), 7.0);
        assert_eq!(f64_at(&bytes, 496), -8.0);
    }

    #[test]
    fn a_buffer_kept_across_messages_is_reused() {
        let mut out = Vec::new();
        encode(&telemetry(), &mut out);
        let capacity = out.capacity();
        encode(&state(), &mut out);
        assert_eq!(out.len(), 624);
        assert_eq!(out.capacity(), capacity);
    }

    #[test]
    fn bytes_of_the_wrong_length_are_refused_with_both_lengths() {
        let bytes = encoded(&state());
        let error = decode::<PlantState>(&bytes[..100]).unwrap_err();
        assert_eq!(
            error,
            WireError::Length {
                kind: "state",
                expected: 624,
                received: 100
            }
        );
        assert!(error.to_string().contains("100 bytes"), "{error}");
        assert!(decode::<PlantState>(&[]).is_err());
    }

    #[test]
    fn another_protocol_version_is_refused_and_named() {
        let mut bytes = encoded(&state());
        bytes[0..4].copy_from_slice(&(PROTOCOL_VERSION + 1).to_le_bytes());
        let error = decode::<PlantState>(&bytes).unwrap_err();
        assert!(
            matches!(
                error,
                WireError::Header {
                    source: HeaderError::ProtocolVersion { received, .. },
                    ..
                } if received == PROTOCOL_VERSION + 1
            ),
            "{error:?}"
        );
    }

    #[test]
    fn a_header_naming_another_message_size_is_refused() {
        let mut bytes = encoded(&command());
        bytes[4..8].copy_from_slice(&624_u32.to_le_bytes());
        assert!(matches!(
            decode::<ControlCommand>(&bytes),
            Err(WireError::Header {
                source: HeaderError::MessageSize { .. },
                ..
            })
        ));
    }

    #[test]
    fn a_command_is_not_taken_for_a_state_or_telemetry() {
        let bytes = encoded(&command());
        assert!(matches!(
            decode::<PlantState>(&bytes),
            Err(WireError::Length { .. })
        ));
        assert!(matches!(
            decode::<Telemetry>(&bytes),
            Err(WireError::Length { .. })
        ));
    }
}
