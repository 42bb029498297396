//! The controller the real-time loop holds: one of the five laws, chosen by the config and
//! dispatched statically (a `match`, no vtable, no allocation).

use crate::CHANNELS;
use auvms_config::ConfigError;
use auvms_config::ConfigFile;

use super::config::{ControllerConfig, ControllerKind};
use super::{
    Cflc, ControlOutput, Controller, Fsmadrc, InputCoupling, Ladrc, Measurement, NonFiniteInput,
    OutputLimits, Pid, Smadrc,
};
use crate::reference::ReferenceSample;

// Held by value (about 1.7 kB for FSMADRC): boxing the large variant would only put the
// real-time state behind a pointer.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum AnyController {
    Fsmadrc(Fsmadrc),
    Smadrc(Smadrc),
    Ladrc(Ladrc),
    Pid(Pid),
    Cflc(Cflc),
}

impl AnyController {
    /// Builds the law `config.kind` after validating the config and `actuator_limits` (the
    /// scenario's, N and N m). The output limits are per channel the tighter of the actuator
    /// limits and the config's optional `output_limits`.
    pub fn from_config(
        config: &ControllerConfig,
        actuator_limits: &[f64; CHANNELS],
    ) -> Result<Self, ConfigError> {
        config.validate()?;
        let limits = OutputLimits::new(config.effective_limits(actuator_limits)?)?;
        let (b0, h) = (&config.b0, config.sample_period_s);
        Ok(match config.kind {
            ControllerKind::Fsmadrc => Self::Fsmadrc(Fsmadrc::new(&config.fsmadrc, b0, h, limits)),
            ControllerKind::Smadrc => Self::Smadrc(Smadrc::new(&config.smadrc, b0, h, limits)),
            ControllerKind::Ladrc => Self::Ladrc(Ladrc::new(&config.ladrc, b0, h, limits)),
            ControllerKind::Pid => Self::Pid(Pid::new(&config.pid, h, limits)),
            ControllerKind::Cflc => Self::Cflc(Cflc::new(&config.cflc, h, limits)),
        })
    }

    pub fn kind(&self) -> ControllerKind {
        match self {
            Self::Fsmadrc(_) => ControllerKind::Fsmadrc,
            Self::Smadrc(_) => ControllerKind::Smadrc,
            Self::Ladrc(_) => ControllerKind::Ladrc,
            Self::Pid(_) => ControllerKind::Pid,
            Self::Cflc(_) => ControllerKind::Cflc,
        }
    }
}

macro_rules! dispatch {
    ($self:expr, $c:ident => $body:expr) => {
        match $self {
            AnyController::Fsmadrc($c) => $body,
            AnyController::Smadrc($c) => $body,
            AnyController::Ladrc($c) => $body,
            AnyController::Pid($c) => $body,
            AnyController::Cflc($c) => $body,
        }
    };
}

impl AnyController {
    /// Adapts the law to a sensor suite ([`crate::sensing`]); without one (perfect sensing)
    /// it is never called and the law runs as designed.
    /// `b0` are the config's input gains, for the observer prefilter of PID and CFLC.
    pub fn apply_sensing(&mut self, sensing: &crate::sensing::Sensing, b0: &[f64; CHANNELS]) {
        match self {
            Self::Fsmadrc(c) => c.apply_sensing(sensing),
            Self::Smadrc(c) => c.apply_sensing(sensing),
            Self::Ladrc(c) => c.apply_sensing(sensing),
            Self::Pid(c) => c.apply_sensing(sensing, b0),
            Self::Cflc(c) => c.apply_sensing(sensing, b0),
        }
    }
}

impl Controller for AnyController {
    fn name(&self) -> &'static str {
        dispatch!(self, c => c.name())
    }

    fn reset(&mut self, measurement: &Measurement, u_prev: &[f64; CHANNELS]) {
        dispatch!(self, c => c.reset(measurement, u_prev))
    }

    fn resume(&mut self, measurement: &Measurement, u_applied: &[f64; CHANNELS]) {
        dispatch!(self, c => c.resume(measurement, u_applied))
    }

    fn take_over(
        &mut self,
        measurement: &Measurement,
        reference: &ReferenceSample,
        u_applied: &[f64; CHANNELS],
        u_target: &[f64; CHANNELS],
    ) {
        dispatch!(self, c => c.take_over(measurement, reference, u_applied, u_target))
    }

    fn set_input_gains(&mut self, b0: &[f64; CHANNELS]) {
        dispatch!(self, c => c.set_input_gains(b0))
    }

    fn set_input_coupling(&mut self, coupling: &InputCoupling) {
        dispatch!(self, c => c.set_input_coupling(coupling))
    }

    fn step(
        &mut self,
        measurement: &Measurement,
        reference: &ReferenceSample,
        u_applied: &[f64; CHANNELS],
    ) -> Result<ControlOutput, NonFiniteInput> {
        dispatch!(self, c => c.step(measurement, reference, u_applied))
    }
}
