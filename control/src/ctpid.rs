//! The computed-torque PID baseline: the PID of [`crate::pid`] on each channel's acceleration,
//! mapped to forces through the controller's nominal model, the same model the ADRC family
//! decouples its inputs through (`b0_mode`). It is what a model-based PID gets from the
//! nominal inertia, so that comparing it with FSMADRC separates the model from the law.

use crate::CHANNELS;

use super::config::{ControllerKind, CtPidGains};
use super::{
    check_inputs, check_result, ControlOutput, Controller, FilteredDerivative, InputCoupling,
    Measurement, NonFiniteInput, OutputLimits,
};
use crate::pid::clamped_integral;
use crate::prefilter::{self, Prefilter};
use crate::reference::ReferenceSample;
use crate::sensing::BaselineSuite;

/// `u = M(q) (y_d'' + kd (y_d' - y'_f) + kp e + I) + n(q)`, `e = y_d - y`, `I = int ki e`:
/// computed torque (inverse dynamics control) with a PID outer loop (Siciliano, Sciavicco,
/// Villani, Oriolo, *Robotics: Modelling, Planning and Control*, 2009, section 8.5.2:
/// `u = B(q) y + n(q, q')` with the outer loop `y = q_d'' + K_D e' + K_P e`, here with an
/// integral term added). On the nominal plant `M q'' + n = u` the channels decouple into
/// `q'' = y`, so the error obeys `e^(3) + kd e'' + kp e' + ki e = 0`, whose poles the gains
/// place ([`CtPidGains::pole_placement`]).
///
/// * `M(q)`: the nominal inertia the real-time loop sets each tick
///   ([`Controller::set_input_coupling`] under `b0_mode = "decoupled"`; its diagonal
///   `1 / b0_i` under `"model"` through [`Controller::set_input_gains`], and under `"fixed"`
///   the config's `b0`).
/// * `n(q)`: the nominal model's restoring forces, the joints' weight and buoyancy (the joint
///   entries of `G(q)`, eq. 1), set each tick ([`Controller::set_nominal_bias`]; zero under
///   `"fixed"`). Coriolis, damping, drag and the hull's restoring wrench are not in the
///   controller's nominal model (the simulator alone evaluates them), so the integral takes
///   them, as the PID's does.
/// * As the PID: derivative on measurement through a first-order filter; the integral `I`
///   (an acceleration, m/s^2 or rad/s^2) set for a bumpless start; clamping anti-windup per
///   channel, in the channel's acceleration (`I_i` grows only until the channel's command
///   reaches its limit, and stays within the acceleration `limit_i / M_ii` itself).
#[derive(Debug, Clone, PartialEq)]
pub struct CtPid {
    gains: CtPidGains,
    h: f64,
    limits: OutputLimits,
    integral: [f64; CHANNELS],
    rate: [FilteredDerivative; CHANNELS],
    /// The nominal inertia and its inverse the next step maps through.
    coupling: InputCoupling,
    /// The nominal restoring forces `n(q)` the next step adds, N and N m.
    bias: [f64; CHANNELS],
    /// Under a sensor suite, what the law reads position and rate through.
    filter: Option<Prefilter>,
}

/// The diagonal inertia `diag(1 / b0)` of input gains `b0` (positive, finite).
fn diagonal(b0: &[f64; CHANNELS]) -> InputCoupling {
    let mut coupling = InputCoupling {
        m: [[0.0; CHANNELS]; CHANNELS],
        m_inv: [[0.0; CHANNELS]; CHANNELS],
    };
    for (i, &b) in b0.iter().enumerate() {
        coupling.m[i][i] = 1.0 / b;
        coupling.m_inv[i][i] = b;
    }
    coupling
}

impl CtPid {
    /// `gains`, `b0` and `h` as checked by the config; `limits` the effective output limits.
    /// Until the loop sets the nominal model, the inertia is `diag(1 / b0)` and `n = 0`.
    pub fn new(gains: &CtPidGains, b0: &[f64; CHANNELS], h: f64, limits: OutputLimits) -> Self {
        Self {
            gains: gains.clone(),
            h,
            limits,
            integral: [0.0; CHANNELS],
            rate: gains.derivative_filter_s.map(FilteredDerivative::new),
            coupling: diagonal(b0),
            bias: [0.0; CHANNELS],
            filter: None,
        }
    }

    /// The law under a sensor suite, sized like the PID's ([`crate::pid::Pid::with_suite`])
    /// at its force gains on `b0` ([`CtPid::loop_gains`]): position and rate read through the
    /// suite's filter, the three poles slowed alike by its bandwidth factors.
    pub(crate) fn with_suite(
        gains: &CtPidGains,
        suite: &BaselineSuite,
        b0: &[f64; CHANNELS],
        h: f64,
        limits: OutputLimits,
    ) -> Self {
        let mut gains = gains.clone();
        for (i, &a) in suite.bandwidth_scale.iter().enumerate() {
            gains.kp[i] *= a * a;
            gains.kd[i] *= a;
            gains.ki[i] *= a * a * a;
        }
        Self {
            filter: Some(suite.filter),
            ..Self::new(&gains, b0, h, limits)
        }
    }

    /// The force gains `(kp / b0, kd / b0)` on the position and rate errors of a channel of
    /// input gain `b0` (`M_ii = 1 / b0`), per channel.
    pub(crate) fn loop_gains(gains: &CtPidGains, b0: &[f64; CHANNELS]) -> [(f64, f64); CHANNELS] {
        std::array::from_fn(|i| (gains.kp[i] / b0[i], gains.kd[i] / b0[i]))
    }

    /// The outer loop's acceleration without the integral, `y_d'' + kd (y_d' - y') + kp e`.
    fn acceleration(&self, i: usize, reference: &ReferenceSample, e: f64, y_dot: f64) -> f64 {
        let g = &self.gains;
        reference.acc[i] + g.kd[i] * (reference.vel[i] - y_dot) + g.kp[i] * e
    }

    /// The force `M a + n`.
    fn force(&self, a: &[f64; CHANNELS]) -> [f64; CHANNELS] {
        let mut u = self.coupling.force(a);
        for (u, n) in u.iter_mut().zip(&self.bias) {
            *u += n;
        }
        u
    }

    /// The integral acceleration whose force `M I + n` is `u` (so that a step at zero error
    /// and rest commands `u`), each channel within the limits; channels where that is not
    /// finite keep theirs.
    fn seat_integral(&mut self, u: &[f64; CHANNELS], pd: &[f64; CHANNELS]) {
        let held: [f64; CHANNELS] =
            std::array::from_fn(|i| self.limits.clamp(i, u[i]) - self.bias[i]);
        let a = self.coupling.acceleration(&held);
        for (i, (&a, &pd)) in a.iter().zip(pd).enumerate() {
            let integral = a - pd;
            if integral.is_finite() {
                self.integral[i] = integral;
            }
        }
    }

    /// The step's integral after clamping anti-windup ([`clamped_integral`], the PID's rule in
    /// the channel's acceleration): channel `i`'s candidate against what the rest of its
    /// command, `u_i - M_ii I_i` at the current integrals, leaves of its limit. A channel
    /// without a positive finite `M_ii` keeps its integral.
    fn clamped(&self, a_pd: &[f64; CHANNELS], candidate: &[f64; CHANNELS]) -> [f64; CHANNELS] {
        let current = self.integral;
        let a: [f64; CHANNELS] = std::array::from_fn(|i| a_pd[i] + current[i]);
        let u = self.force(&a);
        std::array::from_fn(|i| {
            let m_ii = self.coupling.m[i][i];
            if !(m_ii.is_finite() && m_ii > 0.0) {
                return current[i];
            }
            let rest = (u[i] - m_ii * current[i]) / m_ii;
            let limit = self.limits.get(i) / m_ii;
            if rest.is_finite() {
                clamped_integral(limit, candidate[i], current[i], rest)
            } else {
                current[i]
            }
        })
    }
}

impl Controller for CtPid {
    fn name(&self) -> &'static str {
        ControllerKind::CtPid.name()
    }

    /// The integral takes the held force through the nominal model, so a plant at rest on its
    /// reference sees the same force on the next tick.
    fn reset(&mut self, measurement: &Measurement, u_prev: &[f64; CHANNELS]) {
        FilteredDerivative::reseat_all(&mut self.rate, measurement);
        self.seat_integral(u_prev, &[0.0; CHANNELS]);
        if let Some(filter) = &mut self.filter {
            filter.reset(measurement, u_prev);
        }
    }

    /// The integral (the acceleration that balanced the disturbance) is kept.
    fn resume(&mut self, measurement: &Measurement, u_applied: &[f64; CHANNELS]) {
        prefilter::resume(&mut self.rate, &mut self.filter, measurement, u_applied);
    }

    /// The derivative filters are re-seated on the measurement and the integral set to what
    /// the next step's outer loop and its own increment `ki h e` leave of `u_target`.
    fn take_over(
        &mut self,
        measurement: &Measurement,
        reference: &ReferenceSample,
        u_applied: &[f64; CHANNELS],
        u_target: &[f64; CHANNELS],
    ) {
        prefilter::resume(&mut self.rate, &mut self.filter, measurement, u_applied);
        let elapsed_s = measurement.elapsed_s(self.h);
        let pd: [f64; CHANNELS] = std::array::from_fn(|i| {
            let e = reference.pos[i] - measurement.q[i];
            let y_dot = self.rate[i].peek(measurement.q[i], elapsed_s);
            self.acceleration(i, reference, e, y_dot) + self.gains.ki[i] * elapsed_s * e
        });
        self.seat_integral(u_target, &pd);
    }

    /// The nominal inertia from the next step on.
    fn set_input_coupling(&mut self, coupling: &InputCoupling) {
        self.coupling = *coupling;
    }

    /// The inertia `diag(1 / b0)` from the next step on (`b0_mode = "model"`).
    fn set_input_gains(&mut self, b0: &[f64; CHANNELS]) {
        self.coupling = diagonal(b0);
    }

    fn set_nominal_bias(&mut self, bias: &[f64; CHANNELS]) {
        self.bias = *bias;
    }

    fn step(
        &mut self,
        measurement: &Measurement,
        reference: &ReferenceSample,
        u_applied: &[f64; CHANNELS],
    ) -> Result<ControlOutput, NonFiniteInput> {
        check_inputs(measurement, reference, u_applied)?;
        check_result("nominal restoring force", &self.bias)?;
        let elapsed_s = measurement.elapsed_s(self.h);
        let mut rate = self.rate;
        let saved = self.filter;
        let (q, observed_rate) =
            prefilter::read(&mut self.filter, measurement, reference, u_applied);
        let mut rates = [0.0; CHANNELS];
        let mut a_pd = [0.0; CHANNELS];
        let mut candidate = [0.0; CHANNELS];
        for i in 0..CHANNELS {
            let e = reference.pos[i] - q[i];
            let filtered = rate[i].step(q[i], elapsed_s, measurement.is_fresh(i));
            rates[i] = observed_rate.map_or(filtered, |z2| z2[i]);
            a_pd[i] = self.acceleration(i, reference, e, rates[i]);
            candidate[i] = self.integral[i] + self.gains.ki[i] * elapsed_s * e;
        }
        let integral = self.clamped(&a_pd, &candidate);
        let a: [f64; CHANNELS] = std::array::from_fn(|i| a_pd[i] + integral[i]);
        let force = self.force(&a);
        let u: [f64; CHANNELS] = std::array::from_fn(|i| self.limits.clamp(i, force[i]));
        let checked = check_result("control output", &u)
            .and(check_result("computed-torque PID integral", &integral))
            .and(check_result("computed-torque PID rate estimate", &rates))
            .and(check_result("computed-torque PID prefiltered position", &q));
        if let Err(refused) = checked {
            self.filter = saved;
            return Err(refused);
        }
        self.integral = integral;
        self.rate = rate;
        Ok(ControlOutput {
            u,
            diagnostics: Default::default(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input_gain::{HeldPayload, InputGainModel};

    const H: f64 = 1e-3;
    /// Task I's start with a payload held from the start: a strongly coupled `M(q)` and a
    /// non-zero `n(q)` on the joints.
    const Q0: [f64; CHANNELS] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.047, 0.524, 0.349];

    fn nominal() -> (InputCoupling, [f64; CHANNELS]) {
        let held = HeldPayload {
            mass_kg: 3.25,
            density_kg_m3: 2700.0,
            attach_s: 0.0,
            detach_s: f64::INFINITY,
        };
        let mut model = InputGainModel::new(&auvms_model::default_model(), &[held], &Q0);
        let coupling = *model.coupling(&Q0, 0.0).expect("a finite configuration");
        (coupling, model.holding_command(&Q0, 0.0))
    }

    /// The nominal plant `M q'' + n = u + d` (the model's `M` and `n` held at `Q0`), started
    /// at rest at `q0` under the holding force, driven by the law towards `Q0` for `ticks`
    /// periods; returns the position error of every tick.
    fn run(
        law: &mut CtPid,
        q0: [f64; CHANNELS],
        d: [f64; CHANNELS],
        ticks: usize,
    ) -> Vec<[f64; CHANNELS]> {
        let (coupling, n) = nominal();
        law.set_input_coupling(&coupling);
        law.set_nominal_bias(&n);
        let reference = ReferenceSample {
            pos: Q0,
            ..ReferenceSample::default()
        };
        let (mut q, mut qd) = (q0, [0.0; CHANNELS]);
        law.reset(&Measurement::next(q, qd), &n);
        let mut u = n;
        let mut errors = Vec::with_capacity(ticks);
        for _ in 0..ticks {
            u = law
                .step(&Measurement::next(q, qd), &reference, &u)
                .expect("finite")
                .u;
            let net: [f64; CHANNELS] = std::array::from_fn(|i| u[i] - n[i] + d[i]);
            let qdd = coupling.acceleration(&net);
            for i in 0..CHANNELS {
                qd[i] += H * qdd[i];
                q[i] += H * qd[i];
            }
            errors.push(std::array::from_fn(|i| Q0[i] - q[i]));
        }
        errors
    }

    fn law(gains: &CtPidGains) -> CtPid {
        let limits = OutputLimits::new([1e9; CHANNELS]).expect("positive limits");
        CtPid::new(gains, &[1.0; CHANNELS], H, limits)
    }

    #[test]
    fn on_the_nominal_model_each_channel_follows_its_triple_pole_alone() {
        // kp = 3 w^2, ki = w^3, kd = 3 w: from e(0) = e0, e'(0) = 0 and no integral yet,
        // `int e` obeys x''' + kd x'' + kp x' + ki x = 0 with x = 0, x' = e0, x'' = 0, so
        // x = e0 (t + w t^2) e^(-w t) and e = x' = e0 (1 + w t - w^2 t^2) e^(-w t).
        let w = 10.0;
        let gains = CtPidGains {
            derivative_filter_s: [0.0; CHANNELS],
            ..CtPidGains::pole_placement(w)
        };
        let e0 = 0.1;
        let joint = 7;
        let mut q0 = Q0;
        q0[joint] -= e0;
        let errors = run(&mut law(&gains), q0, [0.0; CHANNELS], 2000);
        for (k, e) in errors.iter().enumerate() {
            let t = (k + 1) as f64 * H;
            let expected = e0 * (1.0 + w * t - w * w * t * t) * (-w * t).exp();
            // The 1 ms zero-order hold and the differenced rate lag the continuous law by
            // about a period: an error of the order of w h = 1 % of e0.
            assert!(
                (e[joint] - expected).abs() < 0.02 * e0,
                "t = {t}: {} against {expected}",
                e[joint]
            );
            // Through the full inertia the other channels see no force of joint 2's motion.
            for i in (0..CHANNELS).filter(|&i| i != joint) {
                assert!(e[i].abs() < 1e-9, "channel {i} at t = {t}: {}", e[i]);
            }
        }
    }

    #[test]
    fn the_integral_removes_a_constant_unmodelled_force_in_steady_state() {
        let gains = CtPidGains::pole_placement(10.0);
        let d = [5.0, -3.0, 2.0, 1.0, -1.0, 0.5, 0.4, -0.3, 0.2];
        let mut q0 = Q0;
        q0[0] -= 0.05;
        q0[6] += 0.05;
        let errors = run(&mut law(&gains), q0, d, 4000);
        let last = errors.last().expect("ticks");
        for (i, e) in last.iter().enumerate() {
            assert!(e.abs() < 1e-6, "channel {i}: {e}");
        }
        // Without the integral it would settle where kp e balances M^-1 d: far from zero.
        let no_integral = CtPidGains {
            ki: [0.0; CHANNELS],
            ..gains
        };
        let errors = run(&mut law(&no_integral), q0, d, 4000);
        let offset = errors.last().expect("ticks")[6].abs();
        assert!(offset > 1e-4, "joint 1 offset {offset}");
    }

    #[test]
    fn the_integral_stops_growing_while_the_command_is_at_its_limit() {
        let limits = OutputLimits::new([1.0; CHANNELS]).expect("positive limits");
        let mut law = CtPid::new(
            &CtPidGains::pole_placement(10.0),
            &[1.0; CHANNELS],
            H,
            limits,
        );
        let reference = ReferenceSample {
            pos: [1.0; CHANNELS],
            ..ReferenceSample::default()
        };
        let at_rest = Measurement::next([0.0; CHANNELS], [0.0; CHANNELS]);
        law.reset(&at_rest, &[0.0; CHANNELS]);
        for _ in 0..1000 {
            let u = law
                .step(&at_rest, &reference, &[1.0; CHANNELS])
                .expect("finite")
                .u;
            assert_eq!(u, [1.0; CHANNELS]);
        }
        // kp e = 300 alone saturates (M = 1): the integral never grew.
        assert_eq!(law.integral, [0.0; CHANNELS]);
    }
}
