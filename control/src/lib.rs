//! Control laws on the vehicle's nine channels: FSMADRC and the SMADRC / LADRC ablations on
//! the paper's blocks ([`fsmadrc`]), the PID and CFLC baselines (paper sections 3 and 5), and
//! what each runs with under a sensor suite.
//!
//! Every controller is a small state machine over the nine channels behind [`Controller`]:
//! `reset` from a measured state (bumpless), `step` once per tick. No I/O, no allocation per
//! step, and nothing that can panic on a finite input.
//!
//! The layers, in reading order:
//!
//! | module | what it holds |
//! |---|---|
//! | [`leso`], [`sliding`], [`fuzzy`], [`tuner`] | the paper's blocks, from [`fsmadrc`]: the observer (eq. 26-29), the sliding surface (eq. 30-33), Mamdani inference and the tuner of Tables 2 and 3 |
//! | [`kalman`] | the Kalman-corrected observer under a sensor suite, a second [`Estimator`] |
//! | `observer` | each channel's observer (the LESO, or the Kalman one under a suite) and the nine-channel observation stage |
//! | `adrc` | the ADRC family's shaping stage around the paper's blocks, in its order: decoupling through `M(q)` ([`InputCoupling`]), jump smoothing, compensation filter, command filter |
//! | [`smadrc`] | [`Fsmadrc`] (the paper's wiring on nine channels) and the fixed-gain [`Smadrc`] |
//! | [`ladrc`], [`pid`], [`cflc`] | the ablation and the two baselines (eq. 55) |
//! | [`ctpid`] | the computed-torque PID: the PID on accelerations through the nominal model |
//! | `prefilter` | what PID and CFLC read position and rate through under a sensor suite |
//! | [`sensing`] | the sensor-suite design: set-up code that returns each law's observers and gains |
//! | [`config`] | [`ControllerConfig`]: kind, gains, `b0`, limits, validation |
//! | [`input_gain`] | [`InputGainModel`]: `b0` and `M(q)` from the nominal model each tick |
//! | [`reference`](mod@reference) | the scenario's reference trajectories |
//! | `any` | [`AnyController`], what the real-time loop holds, and its set-up from a config |
//!
//! Contract shared by every law:
//! * a step with any non-finite input (measured `q` or `q'`, reference, applied input; also
//!   those a law does not read, since one bad value means the message is broken) returns
//!   [`NonFiniteInput`] and leaves the state as it was; a step whose result would overflow is
//!   refused the same way, so the output is always finite;
//! * the output is clamped per channel to the tighter of the actuator limits the caller passes
//!   and the config's optional `output_limits`;
//! * the ADRC family is fed the input actually applied (after the plant's saturation), so its
//!   disturbance estimate stays honest while saturated;
//! * a measurement says how many sample periods passed since the previous one
//!   ([`Measurement::periods`]); after states the real-time loop missed, observers predict and
//!   integrals and derivatives scale over the time that actually passed.

use auvms_config::{check_range, ConfigError};

use crate::reference::ReferenceSample;

mod adrc;
mod any;
pub mod cflc;
pub mod config;
pub mod ctpid;
pub mod input_gain;
pub mod kalman;
pub mod ladrc;
mod observer;
pub mod pid;
mod prefilter;
pub mod sensing;
pub mod smadrc;

pub use fsmadrc::{fuzzy, leso, sliding, tuner};

pub use adrc::InputCoupling;
pub use any::AnyController;
pub use cflc::Cflc;
pub use config::{ControllerConfig, ControllerKind, InputGainMode};
pub use ctpid::CtPid;
pub use fsmadrc::{ChannelReference, Estimator, FuzzyTuner, Leso, SlidingSurface};
pub use fsmadrc::{TunedGains, TunerRanges};
pub use input_gain::{HeldPayload, InputGainModel};
pub use kalman::KalmanObserver;
pub use ladrc::Ladrc;
pub use pid::Pid;
pub use smadrc::{Fsmadrc, Smadrc};

/// The channels and the references every law steps on are the reference crate's, which the
/// scenario files share without linking the laws.
pub use auvms_reference as reference;
/// The nine channels; [`ALL_FRESH`] is [`Measurement::fresh`] with every channel a new sample.
pub use auvms_reference::{ALL_FRESH, CHANNELS};

/// What the controller measures each tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// `q` (m, rad).
    pub q: [f64; CHANNELS],
    /// `q'` (m/s, rad/s). The ADRC family uses only `q` (and, under a sensor suite, the rate
    /// sensor, [`kalman`]); PID and CFLC may use it for the error derivative. Meaningless
    /// when `rates_measured` is false.
    pub qd: [f64; CHANNELS],
    /// Sample periods since the measurement of the previous step, at least 1: more when the
    /// real-time loop missed states (the plant held the last command meanwhile), so that
    /// observers predict, and integrals and derivatives scale, over the time that actually
    /// passed.
    pub periods: u32,
    /// Bit `i` set when channel `i` is a new sensor sample; a clear bit means the sensor held
    /// its last value, which observers and derivative filters must not read as news.
    pub fresh: u32,
    /// Whether `qd` is measured at all.
    pub rates_measured: bool,
}

impl Measurement {
    /// A measurement one period after the previous one, every channel fresh, rates measured.
    pub fn next(q: [f64; CHANNELS], qd: [f64; CHANNELS]) -> Self {
        Self {
            q,
            qd,
            periods: 1,
            fresh: ALL_FRESH,
            rates_measured: true,
        }
    }

    /// Whether channel `i` is a new sample.
    pub fn is_fresh(&self, i: usize) -> bool {
        self.fresh & (1 << i) != 0
    }

    /// The time since the previous measurement for sample period `h_s`, s.
    pub fn elapsed_s(&self, h_s: f64) -> f64 {
        h_s * f64::from(self.periods.max(1))
    }
}

impl Default for Measurement {
    fn default() -> Self {
        Self::next([0.0; CHANNELS], [0.0; CHANNELS])
    }
}

/// Per-channel internals for telemetry: observer states and the gains chosen this tick
/// (zero where a controller has none).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Diagnostics {
    pub z1: [f64; CHANNELS],
    pub z2: [f64; CHANNELS],
    pub z3: [f64; CHANNELS],
    pub k: [f64; CHANNELS],
    pub w_o: [f64; CHANNELS],
}

/// The result of one step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlOutput {
    /// Generalized force per channel (N, N m), within the controller's output limits.
    pub u: [f64; CHANNELS],
    pub diagnostics: Diagnostics,
}

/// A step refused because an input was not finite. The controller's state is unchanged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("non-finite {what} on channel {channel}")]
pub struct NonFiniteInput {
    pub what: &'static str,
    pub channel: usize,
}

/// A nine-channel control law.
pub trait Controller: Send {
    /// Short name (`fsmadrc`, `pid`, ...).
    fn name(&self) -> &'static str;

    /// Re-initialises all state from a measurement and the input applied last, so that the
    /// next `step` continues without an output step (bumpless).
    fn reset(&mut self, measurement: &Measurement, u_prev: &[f64; CHANNELS]);

    /// Picks up again after an outage within a run (the loop was SAFE: no steps, zero force),
    /// from a measurement and the input applied over its last period. What the controller has
    /// learnt of the disturbance is kept (the observers' `z3`, PID's integral, CFLC's bias);
    /// what tracks the motion is re-seated on the measurement (`z1`, `z2` from `q`, `q'`;
    /// derivative filters), so that the next `step` on this measurement sees no innovation.
    ///
    /// [`Controller::reset`] instead assumes a plant at rest held by `u_prev`: right at a
    /// run's start, wrong after an outage of a few milliseconds, when the plant still moves
    /// and the disturbance (current, drag, payload) is still there. Forgetting `z3` then
    /// makes the first commands slam to the actuator limits while the observer re-learns it.
    fn resume(&mut self, measurement: &Measurement, u_applied: &[f64; CHANNELS]);

    /// Takes over from another law mid-run (bumpless transfer): re-seats on the measurement
    /// like [`Controller::resume`], and sets what stands for the disturbance (the observers'
    /// `z3`, PID's integral, CFLC's bias) so that a `step` on this same measurement, reference
    /// and applied input returns `u_target` (the force the other law commanded last) wherever
    /// the limits allow. From there the law's own dynamics take over at its own pace.
    fn take_over(
        &mut self,
        measurement: &Measurement,
        reference: &ReferenceSample,
        u_applied: &[f64; CHANNELS],
        u_target: &[f64; CHANNELS],
    );

    /// The nominal input gains `b0_i` (positive, finite) from the next step on, for the laws
    /// that use them (the ADRC family); the others ignore them. The step that follows still
    /// predicts the last period with the gains it acted under.
    fn set_input_gains(&mut self, _b0: &[f64; CHANNELS]) {}

    /// The nominal inertia at this step's configuration, through which the ADRC family
    /// decouples its inputs from the next step on (`b0_mode = "decoupled"`, see
    /// [`InputCoupling`]); the other laws ignore it.
    fn set_input_coupling(&mut self, _coupling: &InputCoupling) {}

    /// The nominal model's restoring forces at this step's configuration (N, N m; what
    /// [`InputGainModel::holding_command`] gives), which the computed-torque PID adds to its
    /// command from the next step on; the other laws ignore them.
    fn set_nominal_bias(&mut self, _bias: &[f64; CHANNELS]) {}

    /// One tick: from the measurement, the reference and the input actually applied over the
    /// last period (after saturation), returns the next input.
    fn step(
        &mut self,
        measurement: &Measurement,
        reference: &ReferenceSample,
        u_applied: &[f64; CHANNELS],
    ) -> Result<ControlOutput, NonFiniteInput>;
}

/// Refuses a step whose inputs are not all finite, naming the first bad one.
pub(crate) fn check_inputs(
    measurement: &Measurement,
    reference: &ReferenceSample,
    u_applied: &[f64; CHANNELS],
) -> Result<(), NonFiniteInput> {
    let signals: [(&'static str, &[f64; CHANNELS]); 6] = [
        ("measured q", &measurement.q),
        ("measured q'", &measurement.qd),
        ("reference position", &reference.pos),
        ("reference velocity", &reference.vel),
        ("reference acceleration", &reference.acc),
        ("applied input", u_applied),
    ];
    for (what, values) in signals {
        if let Some(channel) = values.iter().position(|v| !v.is_finite()) {
            return Err(NonFiniteInput { what, channel });
        }
    }
    Ok(())
}

/// Refuses a step whose result overflowed (finite but extreme inputs), so that the caller gets
/// an error and the state stays as it was instead of a non-finite command.
pub(crate) fn check_result(
    what: &'static str,
    values: &[f64; CHANNELS],
) -> Result<(), NonFiniteInput> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(channel) => Err(NonFiniteInput { what, channel }),
        None => Ok(()),
    }
}

/// Channel `i` of a reference sample.
pub(crate) fn channel_reference(reference: &ReferenceSample, i: usize) -> ChannelReference {
    ChannelReference {
        pos: reference.pos[i],
        vel: reference.vel[i],
        acc: reference.acc[i],
    }
}

/// Symmetric output limits `|u_i| <= limit_i` (N, N m), each finite and positive, which the
/// constructor guarantees (so clamping can never panic).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutputLimits([f64; CHANNELS]);

impl OutputLimits {
    /// Refuses a limit that is not finite and positive, naming its channel.
    pub fn new(limits: [f64; CHANNELS]) -> Result<Self, ConfigError> {
        for (i, &limit) in limits.iter().enumerate() {
            check_range(
                &format!("output limit[{i}]"),
                limit,
                f64::MIN_POSITIVE,
                f64::MAX,
            )?;
        }
        Ok(Self(limits))
    }

    /// The limit of channel `i`.
    pub fn get(&self, i: usize) -> f64 {
        self.0[i]
    }

    /// `u` clamped onto channel `i`'s limit. A NaN stays NaN, for the step's result check to catch.
    pub fn clamp(&self, i: usize, u: f64) -> f64 {
        u.clamp(-self.0[i], self.0[i])
    }
}

/// A derivative of a sampled signal through a first-order low-pass `s / (T s + 1)`,
/// discretised by backward differences (stable for every `T >= 0`; `T = 0` is the plain
/// difference quotient).
///
/// A sample the sensor merely held is no news: [`FilteredDerivative::hold`] keeps the rate and
/// lets the time run on, so that the next new sample is differenced over the whole interval
/// instead of reading a 0.25 s step as a jump within 1 ms.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FilteredDerivative {
    /// Filter time constant `T`, s.
    pub time_constant_s: f64,
    previous: f64,
    rate: f64,
    /// Time since the last new sample beyond the current step, s.
    pending_s: f64,
}

impl FilteredDerivative {
    pub fn new(time_constant_s: f64) -> Self {
        Self {
            time_constant_s,
            ..Self::default()
        }
    }

    /// Restarts one filter per channel from the measured `q` and `q'`.
    pub fn reseat_all(filters: &mut [Self; CHANNELS], measurement: &Measurement) {
        for (filter, (&q, &qd)) in filters
            .iter_mut()
            .zip(measurement.q.iter().zip(&measurement.qd))
        {
            filter.reset(q, qd);
        }
    }

    /// Starts from a known value and rate.
    pub fn reset(&mut self, value: f64, rate: f64) {
        self.previous = value;
        self.rate = rate;
        self.pending_s = 0.0;
    }

    /// The filtered rate after the sample `value`, `h` s after the previous step (and any held
    /// ones before it).
    pub fn update(&mut self, value: f64, h: f64) -> f64 {
        let t = self.time_constant_s;
        let h = if self.pending_s > 0.0 {
            self.pending_s + h
        } else {
            h
        };
        self.rate = (t * self.rate + (value - self.previous)) / (t + h);
        self.previous = value;
        self.pending_s = 0.0;
        self.rate
    }

    /// The rate [`FilteredDerivative::update`] would give after `value`, without taking it.
    pub fn peek(&self, value: f64, h: f64) -> f64 {
        let mut probe = *self;
        probe.update(value, h)
    }

    /// A step whose sample was held, `h` s after the previous one: the rate is kept.
    pub fn hold(&mut self, h: f64) -> f64 {
        self.pending_s += h;
        self.rate
    }

    /// [`FilteredDerivative::update`] on a new sample, [`FilteredDerivative::hold`] otherwise.
    pub fn step(&mut self, value: f64, h: f64, fresh: bool) -> f64 {
        if fresh {
            self.update(value, h)
        } else {
            self.hold(h)
        }
    }

    pub fn rate(&self) -> f64 {
        self.rate
    }
}
