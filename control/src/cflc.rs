//! The classic fuzzy logic controller baseline (paper eq. 55): a two-input PD-type Mamdani
//! controller with seven sets per input and the standard 7x7 rule base.

use crate::CHANNELS;

use super::config::{CflcGains, ControllerKind};
use super::{
    check_inputs, check_result, ControlOutput, Controller, FilteredDerivative, Measurement,
    NonFiniteInput, OutputLimits,
};
use crate::prefilter::{self, Prefilter};
use crate::reference::ReferenceSample;
use crate::sensing::BaselineSuite;
use fsmadrc::fuzzy::{partition_centroid, sampled_centroid, MamdaniSpec, Partition};

/// The standard PD rule base (MacVicar-Whelan): `RULES[e_dot][e]` is the output set, sets
/// indexed 0 = NB .. 3 = Z .. 6 = PB; rows are `e_dot` (NB at the top), columns `e` (NB on the
/// left), as in the tuner's tables. Along each anti-diagonal the output is constant: the
/// output set is `clamp(row + column - 3, 0, 6)`, "error plus error rate".
pub const RULES: [[usize; 7]; 7] = [
    [0, 0, 0, 0, 1, 2, 3],
    [0, 0, 0, 1, 2, 3, 4],
    [0, 0, 1, 2, 3, 4, 5],
    [0, 1, 2, 3, 4, 5, 6],
    [1, 2, 3, 4, 5, 6, 6],
    [2, 3, 4, 5, 6, 6, 6],
    [3, 4, 5, 6, 6, 6, 6],
];

/// Normalised input and output universe: seven sets over [-1, 1].
const UNIVERSE: Partition<7> = Partition::new(-1.0, 1.0);

/// The normalised fuzzy surface `U(e_n, e_dot_n)` in [-1, 1], inputs already divided by their
/// ranges (and clamped onto [-1, 1] here); min / min / max / exact centroid.
pub fn fuzzy_surface(e_n: f64, e_dot_n: f64) -> f64 {
    let column = UNIVERSE.fuzzify(e_n);
    let row = UNIVERSE.fuzzify(e_dot_n);
    let mut alpha = [0.0_f64; 7];
    for (r, mu_row) in row.pairs() {
        for (c, mu_column) in column.pairs() {
            let set = RULES[r][c];
            alpha[set] = alpha[set].max(mu_row.min(mu_column));
        }
    }
    UNIVERSE.at(partition_centroid(&alpha))
}

/// The same surface by the plain sampled evaluation (the reference for [`fuzzy_surface`]).
pub fn fuzzy_surface_sampled(e_n: f64, e_dot_n: f64, points: usize) -> f64 {
    let spec = MamdaniSpec {
        column_input: UNIVERSE,
        row_input: UNIVERSE,
        output: UNIVERSE,
        rules: &RULES,
    };
    sampled_centroid(&spec, e_n, e_dot_n, points)
}

/// The rate range `e_dot_max` that damps the linear zone of `K_c`, `e_max` on a channel of
/// input gain `b0` at least by `min_damping` (under a sensor suite,
/// [`crate::sensing::SensingPolicy::cflc_min_damping`]): `e_dot_max` itself where it already
/// does, narrower where it does not. Near zero error the surface has about unit slope in both
/// inputs, so the law is a PD of gains `kp = K_c / e_max`, `kd = K_c / e_dot_max`, whose
/// damping ratio is `kd sqrt(b0 / kp) / 2`. Unchanged for a channel without a finite positive
/// gain, and for `min_damping` 0.
pub fn damped_rate_range(k_c: f64, e_max: f64, e_dot_max: f64, b0: f64, min_damping: f64) -> f64 {
    let kp = k_c / e_max;
    let kd_min = 2.0 * min_damping * (kp / b0).sqrt();
    let range = k_c / kd_min;
    if range.is_finite() && range > 0.0 {
        e_dot_max.min(range)
    } else {
        e_dot_max
    }
}

/// `u = u_bias + K_c U(e / e_max, e_dot / e_dot_max)` per channel, `e = y_d - y`, with
/// `e_dot = y_d' - y'_f` from the measured position through a first-order filter.
///
/// A PD-type law has no integral: under a constant disturbance it settles where
/// `K_c U(e, 0)` balances it, a small offset rather than zero. `u_bias` is the classic
/// "manual reset" of P and PD controllers: zero unless `reset` is given a held force, which it
/// then keeps supplying, so that engaging on a plant at rest is bumpless.
#[derive(Debug, Clone, PartialEq)]
pub struct Cflc {
    gains: CflcGains,
    h: f64,
    limits: OutputLimits,
    bias: [f64; CHANNELS],
    rate: [FilteredDerivative; CHANNELS],
    /// Under a sensor suite, what the law reads position and rate through (without one, the
    /// measured position and the derivative filter).
    filter: Option<Prefilter>,
}

impl Cflc {
    pub fn new(gains: &CflcGains, h: f64, limits: OutputLimits) -> Self {
        Self {
            gains: gains.clone(),
            h,
            limits,
            bias: [0.0; CHANNELS],
            rate: gains.derivative_filter_s.map(FilteredDerivative::new),
            filter: None,
        }
    }

    /// The law under a sensor suite, from its design ([`crate::sensing::baseline_suite`],
    /// sized at [`Cflc::loop_gains`] of `gains`, whose linear zone the set-up has damped,
    /// [`damped_rate_range`]): position and rate read through the suite's filter, the law
    /// slowed by its bandwidth factors. The ranges widen and the output scale `K_c` stays, so
    /// the linear zone's gains `K_c / e_max`, `K_c / e_dot_max` fall by `a^2` and `a`.
    pub(crate) fn with_suite(
        gains: &CflcGains,
        suite: &BaselineSuite,
        h: f64,
        limits: OutputLimits,
    ) -> Self {
        let mut gains = gains.clone();
        for (i, &a) in suite.bandwidth_scale.iter().enumerate() {
            gains.e_max[i] /= a * a;
            gains.e_dot_max[i] /= a;
        }
        Self {
            filter: Some(suite.filter),
            ..Self::new(&gains, h, limits)
        }
    }

    /// The force gains `(K_c / e_max, K_c / e_dot_max)` of the linear zone on the position and
    /// rate errors, per channel: near zero error the normalised surface has about unit slope.
    pub(crate) fn loop_gains(gains: &CflcGains) -> [(f64, f64); CHANNELS] {
        std::array::from_fn(|i| {
            (
                gains.k_c[i] / gains.e_max[i],
                gains.k_c[i] / gains.e_dot_max[i],
            )
        })
    }
}

impl Controller for Cflc {
    fn name(&self) -> &'static str {
        ControllerKind::Cflc.name()
    }

    fn reset(&mut self, measurement: &Measurement, u_prev: &[f64; CHANNELS]) {
        for (i, &u) in u_prev.iter().enumerate() {
            self.bias[i] = self.limits.clamp(i, u);
            self.rate[i].reset(measurement.q[i], measurement.qd[i]);
        }
        if let Some(filter) = &mut self.filter {
            filter.reset(measurement, u_prev);
        }
    }

    /// The bias is kept.
    fn resume(&mut self, measurement: &Measurement, u_applied: &[f64; CHANNELS]) {
        prefilter::resume(&mut self.rate, &mut self.filter, measurement, u_applied);
    }

    /// The derivative filters are re-seated on the measurement and the bias set to what the
    /// next step's fuzzy term leaves of `u_target`.
    fn take_over(
        &mut self,
        measurement: &Measurement,
        reference: &ReferenceSample,
        u_applied: &[f64; CHANNELS],
        u_target: &[f64; CHANNELS],
    ) {
        prefilter::resume(&mut self.rate, &mut self.filter, measurement, u_applied);
        let elapsed_s = measurement.elapsed_s(self.h);
        let g = &self.gains;
        for (i, &target) in u_target.iter().enumerate() {
            let e = reference.pos[i] - measurement.q[i];
            let rate = self.rate[i].peek(measurement.q[i], elapsed_s);
            let e_dot = reference.vel[i] - rate;
            let surface = fuzzy_surface(e / g.e_max[i], e_dot / g.e_dot_max[i]);
            let bias = target - g.k_c[i] * surface;
            if bias.is_finite() {
                self.bias[i] = self.limits.clamp(i, bias);
            }
        }
    }

    fn step(
        &mut self,
        measurement: &Measurement,
        reference: &ReferenceSample,
        u_applied: &[f64; CHANNELS],
    ) -> Result<ControlOutput, NonFiniteInput> {
        check_inputs(measurement, reference, u_applied)?;
        let elapsed_s = measurement.elapsed_s(self.h);
        let g = &self.gains;
        let mut rate = self.rate;
        let saved = self.filter;
        let (q, observed_rate) =
            prefilter::read(&mut self.filter, measurement, reference, u_applied);
        let mut rates = [0.0; CHANNELS];
        let mut u = [0.0; CHANNELS];
        for i in 0..CHANNELS {
            let e = reference.pos[i] - q[i];
            // The derivative filter runs on fresh samples and holds through held ones; under a
            // suite the filter's rate estimate replaces it.
            let filtered = rate[i].step(q[i], elapsed_s, measurement.is_fresh(i));
            rates[i] = observed_rate.map_or(filtered, |z2| z2[i]);
            let e_dot = reference.vel[i] - rates[i];
            // eq. (55): tau = K_c U.
            let surface = fuzzy_surface(e / g.e_max[i], e_dot / g.e_dot_max[i]);
            u[i] = self.limits.clamp(i, self.bias[i] + g.k_c[i] * surface);
        }
        let checked = check_result("control output", &u)
            .and(check_result("CFLC rate estimate", &rates))
            .and(check_result("CFLC prefiltered position", &q));
        if let Err(refused) = checked {
            self.filter = saved;
            return Err(refused);
        }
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

    /// The damping ratio of the linear zone `kd sqrt(b0 / kp) / 2`.
    fn damping(k_c: f64, e_max: f64, e_dot_max: f64, b0: f64) -> f64 {
        (k_c / e_dot_max) * (b0 / (k_c / e_max)).sqrt() / 2.0
    }

    #[test]
    fn the_rate_range_narrows_to_the_damping_floor_and_no_further() {
        // The shipped x channel: about 0.18 before.
        let (k_c, e_max, e_dot_max, b0) = (4.151043e4, 1.915249e-1, 2.837740e1, 0.0128);
        assert!(damping(k_c, e_max, e_dot_max, b0) < 0.2);
        let narrowed = damped_rate_range(k_c, e_max, e_dot_max, b0, 1.0);
        assert!(narrowed < e_dot_max);
        let zeta = damping(k_c, e_max, narrowed, b0);
        assert!((zeta - 1.0).abs() < 1e-12, "{zeta}");
        // Off, it keeps its range.
        assert_eq!(damped_rate_range(k_c, e_max, e_dot_max, b0, 0.0), e_dot_max);
        // The shipped wrist, already damped beyond it, keeps its range.
        let (k_c, e_max, e_dot_max, b0) = (4.165418e1, 1.070066e-1, 8.101713, 73.8);
        assert!(damping(k_c, e_max, e_dot_max, b0) > 1.0);
        assert_eq!(damped_rate_range(k_c, e_max, e_dot_max, b0, 1.0), e_dot_max);
        // No finite gain: unchanged.
        assert_eq!(
            damped_rate_range(k_c, e_max, e_dot_max, 0.0, 1.0),
            e_dot_max
        );
    }
}
