//! One controller's recorded run: the telemetry of every tick, in order.
//!
//! Every source of a run (the iceoryx2 recorder of `auvms run`, the in-process runs of `tune`
//! and `sweep`) produces the same [`Trace`], so metrics, CSV and figures have one input type.

use ipc_types::{ControlCommand, PlantState, Telemetry, CHANNELS};

/// Channel names in `q` order, as CSV headers and figure labels use them.
pub const CHANNEL_NAMES: [&str; CHANNELS] =
    ["x", "y", "z", "phi", "theta", "psi", "th1", "th2", "th3"];

/// Channel units, for axis labels.
pub const CHANNEL_UNITS: [&str; CHANNELS] =
    ["m", "m", "m", "rad", "rad", "rad", "rad", "rad", "rad"];

/// Units of the generalized force on each channel.
pub const FORCE_UNITS: [&str; CHANNELS] = ["N", "N", "N", "N m", "N m", "N m", "N m", "N m", "N m"];

/// The telemetry of one run of one controller.
#[derive(Debug, Clone)]
pub struct Trace {
    /// Controller name (`fsmadrc`, `pid`, ...).
    pub controller: String,
    pub ticks: Vec<Telemetry>,
    /// Every state the plant published and every command the controller sent, in order, where
    /// the source saw them (empty otherwise); they go to the run's MCAP file.
    pub states: Vec<PlantState>,
    pub commands: Vec<ControlCommand>,
    /// Wall time of the simulation alone, s: the in-process runner's loop, or over IPC the
    /// first tick's telemetry to the last one's (no start-up, recording or figures). 0 when
    /// the source does not know it.
    pub sim_wall_s: f64,
    /// The host's steal time over the run, where the source measured it (over IPC).
    pub host_steal: Option<auvms_daemon::timing::HostSteal>,
    /// FSMADRC's tuner output on the reference, against which its activity is measured
    /// ([`crate::metrics::tuner_activity`]); `None` for the laws without a tuner.
    pub tuner_resting: Option<TunerResting>,
}

/// Per channel the `k` (1/s) and `w_o` (rad/s) FSMADRC reports while its tuner rests (its
/// output at zero error and error rate).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TunerResting {
    pub k: [f64; CHANNELS],
    pub w_o: [f64; CHANNELS],
}

impl Trace {
    pub fn new(controller: impl Into<String>, ticks: Vec<Telemetry>) -> Self {
        Self {
            controller: controller.into(),
            ticks,
            states: Vec::new(),
            commands: Vec::new(),
            sim_wall_s: 0.0,
            host_steal: None,
            tuner_resting: None,
        }
    }

    /// Simulated time of tick `i`, s.
    pub fn time_s(&self, i: usize) -> f64 {
        self.ticks[i].sim_time_ns as f64 * 1e-9
    }

    /// Whether the controller went SAFE in the run. In process that happens only when it refused
    /// states (non-finite or beyond the state bounds): the run diverged.
    pub fn went_safe(&self) -> bool {
        self.ticks
            .iter()
            .any(|t| t.mode == ipc_types::CommandMode::Safe as u32)
    }

    /// Whether the controller has an extended state observer (its `z3` or `w_o` is ever
    /// non-zero); PID and CFLC have none, so their disturbance "estimate" means nothing.
    pub fn has_observer(&self) -> bool {
        self.ticks
            .iter()
            .any(|t| t.w_o.iter().chain(t.z3.iter()).any(|&v| v != 0.0))
    }
}

/// A tick with every field zero: the start of records built from other sources (in-process
/// runs, tests).
pub fn blank_telemetry() -> Telemetry {
    let zero = [0.0; CHANNELS];
    Telemetry {
        header: Default::default(),
        state_seq: 0,
        sim_time_ns: 0,
        reference_pos: zero,
        reference_vel: zero,
        reference_acc: zero,
        q: zero,
        qd: zero,
        u: zero,
        z1: zero,
        z2: zero,
        z3: zero,
        k: zero,
        w_o: zero,
        disturbance_true: zero,
        timing: Default::default(),
        mode: 0,
        state_flags: 0,
        law: 0,
        law_switches: 0,
        fresh_mask: ipc_types::ALL_FRESH,
        reserved: 0,
        q_true: zero,
        qd_true: zero,
        thrusts_n: [0.0; ipc_types::MAX_THRUSTERS],
        thruster_count: 0,
        actuator_saturation: 0,
    }
}

/// Tracking error of channel `i` of one tick, `q_true - q_ref`: the plant's true state, not what
/// its sensors measured (the two are equal under perfect sensing); angles wrapped to (-pi, pi]
/// so a yaw that passes +-pi is not a 2 pi error.
pub fn tracking_error(tick: &Telemetry, i: usize) -> f64 {
    let e = tick.q_true[i] - tick.reference_pos[i];
    if (3..6).contains(&i) {
        wrap_angle(e)
    } else {
        e
    }
}

/// `a` wrapped to (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let w = (a + PI).rem_euclid(TAU) - PI;
    if w <= -PI {
        w + TAU
    } else {
        w
    }
}
