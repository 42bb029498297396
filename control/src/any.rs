//! The controller the real-time loop holds: one of the six laws, chosen by the config and
//! dispatched statically (a `match`, no vtable, no allocation).

use crate::CHANNELS;
use auvms_config::ConfigError;
use auvms_config::ConfigFile;

use super::config::{ControllerConfig, ControllerKind};
use super::{
    Cflc, ControlOutput, Controller, CtPid, Fsmadrc, InputCoupling, Ladrc, Measurement,
    NonFiniteInput, OutputLimits, Pid, Smadrc,
};
use crate::cflc::damped_rate_range;
use crate::reference::ReferenceSample;
use crate::sensing::{adrc_suite, baseline_suite, Sensing};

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
    CtPid(CtPid),
}

impl AnyController {
    /// Builds the law `config.kind` after validating the config and `actuator_limits` (the
    /// scenario's, N and N m), for perfect sensing. The output limits are per channel the
    /// tighter of the actuator limits and the config's optional `output_limits`.
    pub fn from_config(
        config: &ControllerConfig,
        actuator_limits: &[f64; CHANNELS],
    ) -> Result<Self, ConfigError> {
        Self::build(config, actuator_limits, None)
    }

    /// [`AnyController::from_config`] under the sensor suite `sensing`: the law with the
    /// observers and gains the suite's design gives it ([`crate::sensing`]).
    pub fn for_sensors(
        config: &ControllerConfig,
        actuator_limits: &[f64; CHANNELS],
        sensing: &Sensing,
    ) -> Result<Self, ConfigError> {
        Self::build(config, actuator_limits, Some(sensing))
    }

    fn build(
        config: &ControllerConfig,
        actuator_limits: &[f64; CHANNELS],
        sensing: Option<&Sensing>,
    ) -> Result<Self, ConfigError> {
        config.validate()?;
        let limits = OutputLimits::new(config.effective_limits(actuator_limits)?)?;
        let (b0, h) = (&config.b0, config.sample_period_s);
        let Some(sensing) = sensing else {
            return Ok(match config.kind {
                ControllerKind::Fsmadrc => {
                    Self::Fsmadrc(Fsmadrc::new(&config.fsmadrc, b0, h, limits))
                }
                ControllerKind::Smadrc => Self::Smadrc(Smadrc::new(&config.smadrc, b0, h, limits)),
                ControllerKind::Ladrc => Self::Ladrc(Ladrc::new(&config.ladrc, b0, h, limits)),
                ControllerKind::Pid => Self::Pid(Pid::new(&config.pid, h, limits)),
                ControllerKind::Cflc => Self::Cflc(Cflc::new(&config.cflc, h, limits)),
                ControllerKind::CtPid => Self::CtPid(CtPid::new(&config.ctpid, b0, h, limits)),
            });
        };
        let adrc = |w_o: &[f64; CHANNELS], loop_gains| {
            adrc_suite(sensing, b0, w_o, h, &limits, loop_gains)
        };
        let baseline = |loop_gains| baseline_suite(sensing, b0, h, &limits, loop_gains);
        Ok(match config.kind {
            ControllerKind::Fsmadrc => {
                let (w_o, loop_gains) = Fsmadrc::resting_loop(&config.fsmadrc);
                let suite = adrc(&w_o, &loop_gains);
                Self::Fsmadrc(Fsmadrc::with_suite(&config.fsmadrc, &suite, limits))
            }
            ControllerKind::Smadrc => {
                let gains = &config.smadrc;
                let suite = adrc(&gains.w_o, &Smadrc::loop_gains(gains));
                Self::Smadrc(Smadrc::with_suite(gains, &suite, limits))
            }
            ControllerKind::Ladrc => {
                let gains = &config.ladrc;
                let [kp, kd] = Ladrc::loop_gains(gains);
                let suite = adrc(&gains.w_o, &std::array::from_fn(|i| (kp[i], kd[i])));
                Self::Ladrc(Ladrc::with_suite(gains, &suite, limits))
            }
            ControllerKind::Pid => {
                let suite = baseline(&Pid::loop_gains(&config.pid));
                Self::Pid(Pid::with_suite(&config.pid, &suite, h, limits))
            }
            ControllerKind::Cflc => {
                // The linear zone damped at least by the policy's floor before the design
                // sizes the law.
                let mut gains = config.cflc.clone();
                let zeta = sensing.policy.cflc_min_damping;
                for (i, &b) in b0.iter().enumerate() {
                    gains.e_dot_max[i] = damped_rate_range(
                        gains.k_c[i],
                        gains.e_max[i],
                        gains.e_dot_max[i],
                        b,
                        zeta,
                    );
                }
                let suite = baseline(&Cflc::loop_gains(&gains));
                Self::Cflc(Cflc::with_suite(&gains, &suite, h, limits))
            }
            ControllerKind::CtPid => {
                let gains = &config.ctpid;
                let suite = baseline(&CtPid::loop_gains(gains, b0));
                Self::CtPid(CtPid::with_suite(gains, &suite, b0, h, limits))
            }
        })
    }

    /// FSMADRC's `k` and `w_o` on the reference ([`Fsmadrc::resting_diagnostics`]); `None`
    /// for the laws without a tuner.
    pub fn tuner_resting(&self) -> Option<([f64; CHANNELS], [f64; CHANNELS])> {
        match self {
            Self::Fsmadrc(law) => Some(law.resting_diagnostics()),
            _ => None,
        }
    }

    pub fn kind(&self) -> ControllerKind {
        match self {
            Self::Fsmadrc(_) => ControllerKind::Fsmadrc,
            Self::Smadrc(_) => ControllerKind::Smadrc,
            Self::Ladrc(_) => ControllerKind::Ladrc,
            Self::Pid(_) => ControllerKind::Pid,
            Self::Cflc(_) => ControllerKind::Cflc,
            Self::CtPid(_) => ControllerKind::CtPid,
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
            AnyController::CtPid($c) => $body,
        }
    };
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

    fn set_nominal_bias(&mut self, bias: &[f64; CHANNELS]) {
        dispatch!(self, c => c.set_nominal_bias(bias))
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
