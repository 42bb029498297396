//! Zero-copy messages.
//!
//! Every message is plain `#[repr(C)]` data: fixed-size arrays of `f64`, integers, no pointers,
//! no heap, no strings, so a publisher writes it straight into a loaned shared-memory sample and a
//! subscriber reads it in place. The iceoryx2 type name carries the protocol version, so a peer
//! built from another version cannot even open the service; the [`Header`] repeats the version
//! and the message size so that a mismatch that slips past the type name (a hand-edited type
//! name, a foreign publisher) is still caught when the sample is read.
//!
//! Channel order everywhere is the paper's `q = [x, y, z, phi, theta, psi, th1, th2, th3]`
//! (earth-frame NED position in m, ZYX Euler angles in rad, joint angles in rad).

use iceoryx2::prelude::ZeroCopySend;

/// The channel count and the all-fresh mask are the reference crate's, which every side of
/// the wire shares; the messages carry one array entry or mask bit per channel.
pub use auvms_reference::{ALL_FRESH, CHANNELS};

/// Bumped whenever a message's fields change meaning or layout.
pub const PROTOCOL_VERSION: u32 = 5;

/// What starts every message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[type_name("auvms::Header.v5")]
#[repr(C)]
pub struct Header {
    /// [`PROTOCOL_VERSION`] of the sender.
    pub protocol_version: u32,
    /// `size_of` the whole message as the sender compiled it.
    pub message_size: u32,
    /// Identifies one run (session) of the plant; a new plant process or a new scenario start
    /// gets a new id. Zero is never a valid run id.
    pub run_id: u64,
    /// Per-run sequence number, starting at 0 and increasing by one per message.
    pub seq: u64,
    /// `CLOCK_MONOTONIC` time at which the sender published the message, ns.
    pub publish_time_ns: u64,
}

/// Why a received message is not usable.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum HeaderError {
    #[error("peer speaks protocol version {received}, this build speaks {expected}")]
    ProtocolVersion { expected: u32, received: u32 },
    #[error(
        "peer's message is {received} bytes, this build's is {expected} bytes (layout mismatch)"
    )]
    MessageSize { expected: u32, received: u32 },
}

impl Header {
    /// A header for a message of type `T` sent now by this build.
    pub fn new<T>(run_id: u64, seq: u64, publish_time_ns: u64) -> Self {
        Self {
            protocol_version: PROTOCOL_VERSION,
            message_size: size_of::<T>() as u32,
            run_id,
            seq,
            publish_time_ns,
        }
    }

    /// Checks that the header was written by a peer with this build's protocol and the same
    /// layout of `T`.
    pub fn check<T>(&self) -> Result<(), HeaderError> {
        if self.protocol_version != PROTOCOL_VERSION {
            return Err(HeaderError::ProtocolVersion {
                expected: PROTOCOL_VERSION,
                received: self.protocol_version,
            });
        }
        let expected = size_of::<T>() as u32;
        if self.message_size != expected {
            return Err(HeaderError::MessageSize {
                expected,
                received: self.message_size,
            });
        }
        Ok(())
    }
}

/// Bit flags of [`PlantState::flags`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StateFlags(pub u32);

impl StateFlags {
    /// The plant has no fresh command: the last one is older than its `hold_last_ms`, and the
    /// force applied is that command ramping to zero over `safe_ramp_ms`, or zero.
    pub const COMMAND_TIMEOUT: u32 = 1 << 0;
    /// A payload is attached at the end effector.
    pub const PAYLOAD_ATTACHED: u32 = 1 << 1;
    /// This is the last state of the run (the scenario's duration is reached).
    pub const RUN_END: u32 = 1 << 2;
    /// The plant runs in lockstep: it waits for the command answering each state.
    pub const LOCKSTEP: u32 = 1 << 3;
    /// A fault was injected into this state (tests and demos only).
    pub const FAULT_INJECTED: u32 = 1 << 4;
    /// The plant's sensors measure no rates: `qd` is zero and means nothing, and the
    /// controller estimates the rates from `q` (scenario `[sensors] rates_measured = false`).
    /// Clear in every state of a plant that measures its rates, so a producer that predates
    /// sensing is read right.
    pub const RATES_NOT_MEASURED: u32 = 1 << 5;

    pub fn contains(self, bit: u32) -> bool {
        self.0 & bit != 0
    }
}

/// The plant's state after a 1 ms period, published every tick on `{prefix}/plant/state`.
///
/// `q` and `qd` are what the plant's sensors measured (the scenario's `[sensors]`; with none,
/// perfect sensing: they equal `q_true` and `qd_true` bit for bit). The controller reads only
/// the measured values and `fresh_mask`; the true ones are for telemetry and scoring.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("auvms::PlantState.v5")]
#[repr(C)]
pub struct PlantState {
    pub header: Header,
    /// Simulated time since the start of the run, ns.
    pub sim_time_ns: u64,
    /// Measured generalized coordinates `q` (m, rad): noise, bias, quantization, sample-and-hold
    /// and latency of the plant's sensors applied.
    pub q: [f64; CHANNELS],
    /// Measured rates `q'` in q-coordinates (m/s, rad/s; Euler-angle rates, not body rates).
    /// Zero when the flag [`StateFlags::RATES_NOT_MEASURED`] is set.
    pub qd: [f64; CHANNELS],
    /// True `q''` over the last step (simulation only), m/s^2, rad/s^2.
    pub qdd_true: [f64; CHANNELS],
    /// True total disturbance per channel `xi_i = q_i'' - b0_i u_i` (paper eq. 23-24), in the
    /// units of `q''`; for scoring observers only.
    pub disturbance_true: [f64; CHANNELS],
    /// The generalized force actually applied over the last step (after the plant's own
    /// limits and timeout handling), N and N m in q-coordinates.
    pub u_applied: [f64; CHANNELS],
    /// Round trip measured at the plant for the previous state: its publish time to the
    /// receipt of the command answering it, ns (0 when there was none).
    pub last_round_trip_ns: u64,
    /// Age of the command the plant applied over the last step, at the time it applied it, ns
    /// (`u64::MAX` when there was none).
    pub last_command_age_ns: u64,
    /// [`StateFlags`] bits.
    pub flags: u32,
    /// Bit `i` set when channel `i`'s `q` (and `qd`) is a new sensor sample in this state;
    /// clear when the sensor held its last value (below its rate, or in a dropout).
    /// [`ALL_FRESH`] under perfect sensing.
    pub fresh_mask: u32,
    /// True generalized coordinates (m, rad), simulation only: for telemetry and metrics,
    /// never for the controller.
    pub q_true: [f64; CHANNELS],
    /// True rates `q'` (m/s, rad/s), simulation only, as `q_true`.
    pub qd_true: [f64; CHANNELS],
    /// What the plant serves, the same in every state of a run: the controller compares it
    /// with its own set-up before it answers the run's first state.
    pub announced: PlantAnnouncement,
}

/// Longest scenario name a [`PlantAnnouncement`] carries (a longer one is cut).
pub const SCENARIO_NAME_LEN: usize = 32;

/// What a plant serves, repeated in every state so that a controller set up for another
/// scenario or rate refuses the run before its first command, whichever side started first
/// (a service attribute would be fixed by whichever side created the service). The mode is
/// the state's [`StateFlags::LOCKSTEP`] bit, the protocol the [`Header`]'s version.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[type_name("auvms::PlantAnnouncement.v5")]
#[repr(C)]
pub struct PlantAnnouncement {
    /// Digest of the scenario the plant runs, as read from its file or built-in name, before
    /// the plant's own `seed` and `duration_s` overrides; [`Self::NO_SCENARIO`] for a plant
    /// that runs none (hardware).
    pub scenario_digest: u64,
    /// Digest of the plant's model file ([`Self::NO_MODEL`] for hardware): logged by the
    /// controller, not compared (a plant may differ from the controller's nominal model on
    /// purpose).
    pub model_digest: u64,
    /// The plant's period, ns.
    pub period_ns: u64,
    /// The scenario's name, zero-padded UTF-8 (empty with no scenario).
    pub scenario_name: [u8; SCENARIO_NAME_LEN],
}

impl PlantAnnouncement {
    /// The scenario digest of a plant that runs no scenario.
    pub const NO_SCENARIO: u64 = 0;
    /// The model digest of a plant without a model file.
    pub const NO_MODEL: u64 = 0;

    /// The scenario's name (empty with no scenario).
    pub fn scenario_name(&self) -> &str {
        crate::control::text_of(&self.scenario_name)
    }

    /// Whether the plant runs a scenario.
    pub fn has_scenario(&self) -> bool {
        self.scenario_digest != Self::NO_SCENARIO
    }
}

impl PlantState {
    /// State `seq` of run `run_id`, published at `publish_time_ns`, of a plant at rest at the
    /// origin on the tick grid of `period_ns`: every signal zero, no command applied yet. The
    /// starting point of states built by hand (tests, tools); set the fields that matter.
    pub fn at_rest(run_id: u64, seq: u64, period_ns: u64, publish_time_ns: u64) -> Self {
        let zero = [0.0; CHANNELS];
        Self {
            header: Header::new::<Self>(run_id, seq, publish_time_ns),
            sim_time_ns: seq.saturating_mul(period_ns),
            q: zero,
            qd: zero,
            qdd_true: zero,
            disturbance_true: zero,
            u_applied: zero,
            last_round_trip_ns: 0,
            last_command_age_ns: u64::MAX,
            flags: 0,
            fresh_mask: ALL_FRESH,
            q_true: zero,
            qd_true: zero,
            announced: PlantAnnouncement {
                period_ns,
                ..PlantAnnouncement::default()
            },
        }
    }

    /// Whether channel `i`'s measurement is a new sample.
    pub fn is_fresh(&self, i: usize) -> bool {
        self.fresh_mask & (1 << i) != 0
    }

    /// Whether `qd` carries measured rates.
    pub fn rates_measured(&self) -> bool {
        !StateFlags(self.flags).contains(StateFlags::RATES_NOT_MEASURED)
    }
}

/// Where the controller's graded fail-safe stands; the plant applies `u` in every mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum CommandMode {
    /// `u` answers a fresh state.
    Normal = 0,
    /// No fresh state for `stale_after_ticks` or more: the controller is in its safe state,
    /// `u` on the ramp to (or at) its safe command (zero, or holding the arm).
    Safe = 1,
    /// No fresh state for a few ticks: `u` is the law on the observers' prediction, without
    /// a measurement to correct it (at most `degraded_max_ms`, then SAFE).
    Degraded = 2,
}

impl CommandMode {
    pub fn from_u32(value: u32) -> Option<Self> {
        match value {
            0 => Some(Self::Normal),
            1 => Some(Self::Safe),
            2 => Some(Self::Degraded),
            _ => None,
        }
    }

    /// The mode's name in telemetry files and logs: `NORMAL`, `DEGRADED`, `SAFE`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Normal => "NORMAL",
            Self::Degraded => "DEGRADED",
            Self::Safe => "SAFE",
        }
    }

    /// The name of the mode `value` encodes, `UNKNOWN` for none.
    pub fn name_of(value: u32) -> &'static str {
        Self::from_u32(value).map_or("UNKNOWN", Self::name)
    }
}

/// The controller's answer to a state, published on `{prefix}/controller/command`.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("auvms::ControlCommand.v5")]
#[repr(C)]
pub struct ControlCommand {
    /// `run_id` is the run of the state answered; `seq` counts the controller's ticks.
    pub header: Header,
    /// `header.seq` of the state this command was computed from.
    pub state_seq: u64,
    /// `header.publish_time_ns` of that state, so the plant can measure the round trip.
    pub state_publish_time_ns: u64,
    /// Generalized force in q-coordinates (N for x, y, z; N m for the Euler-angle and joint
    /// channels), already within the controller's actuator limits. Always finite.
    pub u: [f64; CHANNELS],
    /// [`CommandMode`] as `u32`.
    pub mode: u32,
    pub reserved: u32,
    /// What the thrusters and joint drives are to do; `thruster_count` 0 (and every field
    /// zero) for the ideal actuator, which applies `u` as it is.
    pub actuators: ActuatorCommand,
}

/// Most thrusters a command carries setpoints for.
pub const MAX_THRUSTERS: usize = 8;
/// Arm joints: the channels after the vehicle's six.
pub const JOINTS: usize = CHANNELS - 6;

/// The actuator side of a [`ControlCommand`]: the law's demand as a body wrench, what the
/// thrusters can attain of it, and their setpoints. With a vehicle, the command's `u` is the
/// attained wrench in q-coordinates (and the joint torques), the force the controller's
/// observers take as applied.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("auvms::ActuatorCommand.v5")]
#[repr(C)]
pub struct ActuatorCommand {
    /// The law's demand as a body wrench `[X, Y, Z, K, M, N]` at the state's attitude, N, N m.
    pub wrench_demand: [f64; 6],
    /// The body wrench the allocated thrusts exert, N, N m.
    pub wrench_attained: [f64; 6],
    /// The allocated thrust per thruster, N (zero past `thruster_count`).
    pub thrusts_n: [f64; MAX_THRUSTERS],
    /// Each thruster's command in its model's units (what its ESC takes: the steady command
    /// that delivers the thrust at the efficiency the allocator assumes).
    pub thruster_commands: [f64; MAX_THRUSTERS],
    /// The joint drives' torque commands, N m.
    pub joint_torques_n_m: [f64; JOINTS],
    /// Thrusters of the vehicle, 0 for the ideal actuator.
    pub thruster_count: u32,
    /// Bit `i` set when thruster `i` is held at one of its bounds; [`Self::AT_BOUND`] when
    /// any is (the allocator's `saturated`: the demand may still be attained);
    /// [`Self::SATURATED`] when the demand was not attained.
    pub saturation: u32,
}

impl ActuatorCommand {
    /// The `saturation` bit of a demand not attained.
    pub const SATURATED: u32 = 1 << 31;
    /// The `saturation` bit of some thruster held at a bound.
    pub const AT_BOUND: u32 = 1 << 30;

    /// Whether the allocator could not attain the demand.
    pub fn saturated(&self) -> bool {
        self.saturation & Self::SATURATED != 0
    }

    /// The same setpoints, each scaled by `share` (a command ramping out).
    pub fn scaled(&self, share: f64) -> Self {
        Self {
            thrusts_n: self.thrusts_n.map(|t| t * share),
            thruster_commands: self.thruster_commands.map(|c| c * share),
            joint_torques_n_m: self.joint_torques_n_m.map(|t| t * share),
            ..*self
        }
    }
}

/// Timing of one controller tick, ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[type_name("auvms::TickTiming.v5")]
#[repr(C)]
pub struct TickTiming {
    /// Actual wake-up minus deadline (negative only if the clock misbehaves).
    pub wake_latency_ns: i64,
    /// Time from the state in hand to the command published and notified (not from the
    /// wake-up: in realtime mode the controller wakes early on purpose and waits for the state).
    pub compute_ns: u64,
    /// Age of the state used, at the time it was read.
    pub state_age_ns: u64,
    /// The plant's last measured round trip (from the state), 0 if unknown.
    pub round_trip_ns: u64,
    /// Missed deadlines so far in this run.
    pub missed_deadlines: u64,
    /// Ticks so far in this run that found no fresh state.
    pub stale_ticks: u64,
}

/// Everything about one controller tick, published on `{prefix}/controller/telemetry`.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("auvms::Telemetry.v5")]
#[repr(C)]
pub struct Telemetry {
    /// `run_id` of the run; `seq` is the controller's tick.
    pub header: Header,
    /// `header.seq` of the state used.
    pub state_seq: u64,
    /// The state's simulated time, ns.
    pub sim_time_ns: u64,
    /// Reference position, velocity and acceleration per channel.
    pub reference_pos: [f64; CHANNELS],
    pub reference_vel: [f64; CHANNELS],
    pub reference_acc: [f64; CHANNELS],
    /// Measurement used (q, q'), as the sensors gave it to the controller.
    pub q: [f64; CHANNELS],
    pub qd: [f64; CHANNELS],
    /// Command published.
    pub u: [f64; CHANNELS],
    /// Observer states: position estimate, rate estimate, total-disturbance estimate.
    pub z1: [f64; CHANNELS],
    pub z2: [f64; CHANNELS],
    pub z3: [f64; CHANNELS],
    /// Sliding gain k and observer bandwidth w_o (rad/s) chosen this tick (zero for
    /// controllers without them).
    pub k: [f64; CHANNELS],
    pub w_o: [f64; CHANNELS],
    /// The plant's true total disturbance from the state (simulation only).
    pub disturbance_true: [f64; CHANNELS],
    pub timing: TickTiming,
    /// [`CommandMode`] of the published command.
    pub mode: u32,
    /// The state's [`StateFlags`].
    pub state_flags: u32,
    /// The law that computed `u`, a [`crate::LawId`] as `u32` (it changes when an operator
    /// switches the law mid-run, `auvms ctl switch`).
    pub law: u32,
    /// Law switches that took effect so far in this run.
    pub law_switches: u32,
    /// The state's [`PlantState::fresh_mask`].
    pub fresh_mask: u32,
    pub reserved: u32,
    /// The plant's true `q` and `q'` in the state used (simulation only): what metrics score.
    pub q_true: [f64; CHANNELS],
    pub qd_true: [f64; CHANNELS],
    /// The command's allocated thrusts, N ([`ActuatorCommand::thrusts_n`]; zero for the ideal
    /// actuator).
    pub thrusts_n: [f64; MAX_THRUSTERS],
    /// The command's [`ActuatorCommand::thruster_count`] and [`ActuatorCommand::saturation`].
    pub thruster_count: u32,
    pub actuator_saturation: u32,
}

/// A setpoint the controller tracks instead of its scenario's reference
/// (`reference_source = "external"`), published on `{prefix}/controller/reference` by a
/// bridge from another middleware (`auvms-ros2`), already in the project's frames. The
/// controller validates it, rate-limits its way towards it and holds the last good one.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("auvms::ExternalReference.v5")]
#[repr(C)]
pub struct ExternalReference {
    /// `run_id` names the publisher's session (a new process, a new id; never 0); `seq`
    /// counts its messages from 1; `publish_time_ns` is `CLOCK_MONOTONIC`, which the
    /// controller ages the setpoint by.
    pub header: Header,
    /// The setpoint `q`: NED position m, ZYX Euler angles rad, joint angles rad.
    pub q: [f64; CHANNELS],
    /// Bit `i` set when channel `i` carries a setpoint; the controller holds a clear channel
    /// where it was.
    pub channel_mask: u32,
    pub reserved: u32,
    /// Samples the publisher dropped before they got here (bad encoding, a frame it does not
    /// convert, non-finite values), counted since the publisher started.
    pub dropped_at_source: u64,
}

impl ExternalReference {
    /// Message `seq` of publisher session `run_id`, published at `publish_time_ns`: `q` on the
    /// channels of `channel_mask`.
    pub fn new(
        run_id: u64,
        seq: u64,
        publish_time_ns: u64,
        q: [f64; CHANNELS],
        channel_mask: u32,
    ) -> Self {
        Self {
            header: Header::new::<Self>(run_id, seq, publish_time_ns),
            q,
            channel_mask,
            reserved: 0,
            dropped_at_source: 0,
        }
    }
}
