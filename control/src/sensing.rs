//! The sensor-suite design: from what the controller knows of the sensors ([`SensorInfo`]) and
//! a few design choices ([`SensingPolicy`]), the observers and gains every law runs with under
//! a suite. Set-up code only: it returns them, and the laws read them at construction
//! ([`crate::AnyController::for_sensors`]); nothing here runs per tick.
//!
//! Under perfect sensing (no suite: the paper's tasks) nothing here applies and every law runs
//! as designed. Under a suite (the scenario's `[sensors]`, which the controller reads as it
//! reads the reference):
//! * every observer (the ADRC family's, and the one PID and CFLC read position and rate
//!   through) is the [`KalmanObserver`], corrected with the Kalman gains of its sensor's noise,
//!   rate and latency and a disturbance model ([`crate::kalman`]), position and rate samples
//!   each weighed by their variance; the law's `w_o` stays a ceiling. It updates only on fresh
//!   samples and predicts through held ones; the derivative filters of PID and CFLC hold their
//!   rate ([`crate::FilteredDerivative::hold`]);
//! * the ADRC laws cancel the disturbance estimate through a low-pass
//!   ([`SensingPolicy::compensation_bandwidth_rad_s`]): its steps at every sample are noise;
//! * the ADRC laws' command moves from the applied one through a low-pass at a multiple of
//!   the law's own bandwidth ([`SensingPolicy::command_bandwidth_factor`]): the every-tick
//!   samples of encoders, drives and attitude sensor reach it through the rate estimate;
//! * CFLC's linear zone is damped at least a little ([`SensingPolicy::cflc_min_damping`]);
//! * every law's natural frequency stays below the Nyquist frequency of its position samples
//!   ([`SensingPolicy::nyquist_bound`]);
//! * FSMADRC's tuner reads the position error from the estimate, not the measured sample;
//! * a position estimate's jump the noise does not explain (the first fix after an outage, a
//!   start off the reference within the noise) reaches the laws over
//!   [`SensingPolicy::jump_time_s`];
//! * every law lowers its closed-loop bandwidth per channel until the command steps the
//!   samples cause fit one command-variation budget ([`law_bandwidth_scale`],
//!   [`SensingPolicy::command_variation_budget_per_s`]), counting for decoupled laws what an
//!   acceleration moves in every channel ([`Sensing::acceleration_cost`]).
//!
//! `adrc_suite` designs an ADRC law's observers, shaping gains and bandwidth factors,
//! `baseline_suite` PID's and CFLC's measurement filter and bandwidth factors.

use fsmadrc::Leso;

use crate::adrc::{low_pass_gain, JumpSmoothing, ShapingGains};
use crate::kalman::{ChannelNoise, KalmanObserver, SampleSteps};
use crate::observer::Observer;
use crate::prefilter::Prefilter;
use crate::{OutputLimits, CHANNELS};

/// The sensors as the controller sees them, per channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorInfo {
    /// White noise on `q_i` (m, rad).
    pub noise_std: [f64; CHANNELS],
    /// Quantization step of `q_i` (m, rad; 0 = none); it counts as noise of `step / sqrt(12)`.
    pub quantization: [f64; CHANNELS],
    /// Time between new samples of `q_i`, s (the loop period for a sensor that measures
    /// every tick).
    pub sample_interval_s: [f64; CHANNELS],
    /// White noise on the measured rate `q'_i` (m/s, rad/s).
    pub rate_noise_std: [f64; CHANNELS],
    /// Whether rates are measured at all.
    pub rates_measured: bool,
    /// How old a sample of channel `i` is when it arrives, s.
    pub latency_s: [f64; CHANNELS],
}

impl SensorInfo {
    /// The variance of a position sample of channel `i` (m^2, rad^2): its white noise plus
    /// its quantization's `step^2 / 12`.
    pub fn position_var(&self, i: usize) -> f64 {
        let q = self.quantization[i];
        self.noise_std[i].powi(2) + q * q / 12.0
    }
}

/// The design choices under a sensor suite. [`SensingPolicy::default`] is what ships.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensingPolicy {
    /// The disturbance model of the Kalman gains: within this time (s) the disturbance can
    /// wander over the whole acceleration the actuator gives, `limit b0` (one standard
    /// deviation of its random walk). The default, 300 s (a tenth of the reach in 3 s), was
    /// chosen on the shipped suites from 1 to 1000 s (docs/results.md, "Sensing"): faster
    /// models follow the 4 Hz fixes' noise into the disturbance estimate and saturate x.
    pub disturbance_time_s: f64,
    /// Every law's closed-loop bandwidth is lowered, per channel, until the command steps its
    /// fresh samples cause vary the command by at most this much per second (in channel
    /// limits, expected value; [`law_bandwidth_scale`]). 0 turns it off. The default, 1 limit
    /// per second, was chosen on the shipped suites against 0.5 and 0.7, which slow the 4 Hz x
    /// loop first (docs/results.md, "Sensing").
    pub command_variation_budget_per_s: f64,
    /// The ADRC laws compensate the disturbance estimate through a first-order low-pass of
    /// this bandwidth (rad/s; 0: the estimate itself). The estimate's steps at every sample
    /// are noise; the disturbances it follows (payload, current, gravity over the arm's
    /// motion) change over tenths of seconds. Chosen on the shipped suites
    /// (docs/results.md, "Sensing").
    pub compensation_bandwidth_rad_s: f64,
    /// A position estimate's jump the sensors' noise does not explain (the first fix after an
    /// outage, beyond three standard deviations of the settled filter's step; at the start,
    /// the gap from the reference up to three standard deviations of a sample) reaches the
    /// laws over this time constant (s) instead of at once: the laws read the estimate minus
    /// an offset that decays to zero. 0 turns it off. Chosen on the shipped suites
    /// (docs/results.md, "Sensing").
    pub jump_time_s: f64,
    /// The ADRC laws pass their command through a first-order low-pass per channel whose
    /// bandwidth is this many times the law's rate gain after the command budget (SMADRC and
    /// FSMADRC `k + c`, LADRC `2 w_c`, rad/s; 0 turns it off). The encoders, drives and
    /// attitude sensor sample every tick or every few, and their noise reaches the command
    /// through the rate estimate each time; the filter's state is the command the plant
    /// applied last, which the observers read, so its lag is part of what they model.
    /// Chosen on the shipped suites against 1.5, 3 and 5 (docs/results.md, "Sensing").
    pub command_bandwidth_factor: f64,
    /// CFLC's linear zone is damped at least this much (damping ratio;
    /// [`crate::cflc::damped_rate_range`]; 0 turns it off). The tuned ranges (tuned under
    /// perfect sensing) damp it by 0.05 to 0.43 on every channel but the wrist: there the law
    /// works as a relay with a narrow boundary, switching every millisecond on exact
    /// measurements. Slowed to a suite's command budget it works inside that zone, and each
    /// position fix starts a lightly damped swing. Chosen on the sweep's 100 sensor-suite
    /// draws from 0 to 1 (docs/results.md, "Sensing"): up to 0.4 no draw saturates over 1 %,
    /// and from 0 to 0.5 the cost moves from Task I to Task II at about the same sum; 0.3 varies
    /// the command least.
    pub cflc_min_damping: f64,
    /// Every law's natural frequency stays below the Nyquist frequency of its position
    /// samples, `pi / T` ([`nyquist_scale`]): a loop faster than that is closed on a
    /// prediction the samples cannot correct in time. It binds where fixes are slow: at the
    /// shipped 4 Hz the tuned CFLC's x and y loops are at 1.2 times it after the budget (and
    /// FSMADRC's x in Task II at 1.1), PID's at 0.99, and at
    /// 2 to 3.5 Hz fixes (the sweep's slower sensor draws) PID saturated over 1 % of ticks in
    /// 16 of 50 Task I draws without it, 3 with it (docs/results.md, "Sensing"). It is the
    /// hard limit, not a tuned margin.
    pub nyquist_bound: bool,
}

impl Default for SensingPolicy {
    fn default() -> Self {
        Self {
            disturbance_time_s: 300.0,
            command_variation_budget_per_s: 1.0,
            compensation_bandwidth_rad_s: 30.0,
            jump_time_s: 1.0,
            command_bandwidth_factor: 2.0,
            cflc_min_damping: 0.3,
            nyquist_bound: true,
        }
    }
}

impl SensingPolicy {
    /// Channel `i`'s noise model for the Kalman gains, for input gain `b0` and output limit
    /// `limit` (N, N m).
    pub fn channel_noise(&self, info: &SensorInfo, i: usize, b0: f64, limit: f64) -> ChannelNoise {
        let scale = (limit * b0).abs();
        ChannelNoise {
            position_var: info.position_var(i),
            rate_var: info.rates_measured.then(|| info.rate_noise_std[i].powi(2)),
            disturbance_psd: scale * scale / self.disturbance_time_s,
            disturbance_scale: scale,
            latency_s: info.latency_s[i],
        }
    }
}

/// A sensor suite and the policy the laws follow under it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensing {
    pub info: SensorInfo,
    pub policy: SensingPolicy,
    /// For laws decoupled through the nominal inertia (`b0_mode = "decoupled"`): per channel
    /// `j`, the command a unit acceleration of `j` asks for, in channel limits summed over
    /// every channel it reaches, `sum_i |M_ij| / limit_i` (1/(m/s^2), 1/(rad/s^2)), with the
    /// heaviest nominal inertia the task holds ([`acceleration_costs`]). A light joint's
    /// acceleration moves the hull's and the other joints' commands several times more than
    /// its own, so the command budget counts all of it. `None`: each channel's command is its
    /// own, `1 / (b0 limit)`.
    pub acceleration_cost: Option<[f64; CHANNELS]>,
}

/// [`Sensing::acceleration_cost`] from nominal inertias `inertias` (row-major, kg, kg m,
/// kg m^2) and output limits `limits` (N, N m): per channel the largest over `inertias`.
pub fn acceleration_costs(
    inertias: &[[[f64; CHANNELS]; CHANNELS]],
    limits: &[f64; CHANNELS],
) -> [f64; CHANNELS] {
    std::array::from_fn(|j| {
        inertias
            .iter()
            .map(|m| {
                (0..CHANNELS)
                    .map(|i| m[i][j].abs() / limits[i])
                    .sum::<f64>()
            })
            .fold(0.0, f64::max)
    })
}

/// The share of the disturbance estimate's step that reaches a compensation low-passed with
/// gain `alpha` per sample interval (`1 - exp(-w T)`), by standard deviation: the estimate
/// holds between samples, so within an interval the compensation moves monotonically and the
/// interval's variation is its net step; a first-order filter's step on white steps of
/// `sigma` has the variance `alpha sigma^2 / (2 - alpha)`.
pub fn compensation_step_share(alpha: f64) -> f64 {
    let alpha = alpha.clamp(0.0, 1.0);
    (alpha / (2.0 - alpha)).sqrt()
}

/// The smallest [`law_bandwidth_scale`]: a law never slows below a twentieth of its tuned
/// bandwidth, whatever the sensors (the disturbance estimate's own steps may exceed any budget).
pub const MIN_LAW_BANDWIDTH_SCALE: f64 = 0.05;

/// How a law's command follows its estimate, for the command budget of one channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawWeights {
    /// The law's gain on the position error, `q''` per unit (SMADRC `k c`; LADRC `w_c^2`).
    pub position_gain: f64,
    /// Its gain on the rate error, `q''` per unit per second (SMADRC `k + c`; LADRC `2 w_c`).
    pub rate_gain: f64,
    /// The share of the disturbance estimate's step its compensation passes on
    /// ([`compensation_step_share`]; 1 unfiltered).
    pub compensation_share: f64,
    /// The command one unit of `q''` asks for, in channel limits (`1 / (b0 limit)`, or the
    /// [`Sensing::acceleration_cost`] of a decoupled law).
    pub command_per_acceleration: f64,
    /// The law's natural frequency on the channel, rad/s: the square root of its position
    /// gain in `q''` per unit (SMADRC `sqrt(k c)`, LADRC `w_c`, PID `sqrt(kp b0)`), for
    /// [`nyquist_scale`].
    pub natural_frequency_rad_s: f64,
}

/// The largest factor in `(0, 1]` on a law's bandwidth that keeps its natural frequency
/// `natural_frequency_rad_s` at or below the Nyquist frequency `pi / T` of position samples
/// every `sample_interval_s` ([`SensingPolicy::nyquist_bound`]); 1 for a law without one.
pub fn nyquist_scale(natural_frequency_rad_s: f64, sample_interval_s: f64) -> f64 {
    let nyquist = std::f64::consts::PI / sample_interval_s;
    if natural_frequency_rad_s > nyquist {
        nyquist / natural_frequency_rad_s
    } else {
        1.0
    }
}

/// The factor in `[MIN_LAW_BANDWIDTH_SCALE, 1]` on a law's closed-loop bandwidth that holds the
/// command variation its sensor's samples cause to `budget_per_s` (channel limits per second).
///
/// A fresh sample steps the estimate by the settled Kalman gains
/// ([`SampleSteps`]). The law passes the steps of `z1` and `z2` on through its
/// gains, scaled by `a^2` and `a` when its bandwidth is scaled by `a` (both poles), and the
/// disturbance estimate's through its compensation; the two parts are counted as independent
/// (the filtered compensation lags the sample that moved the gains' part). A step of standard
/// deviation `sigma` every `T` varies the command by `sqrt(2 / pi) sigma / T` per second. The
/// largest `a` within the budget, by bisection.
pub fn law_bandwidth_scale(
    steps: &SampleSteps,
    law: &LawWeights,
    sample_interval_s: f64,
    budget_per_s: f64,
) -> f64 {
    if budget_per_s <= 0.0 {
        return 1.0;
    }
    let variation = |a: f64| {
        command_variation_per_s(
            steps,
            &LawWeights {
                position_gain: a * a * law.position_gain,
                rate_gain: a * law.rate_gain,
                ..*law
            },
            sample_interval_s,
        )
    };
    if variation(1.0) <= budget_per_s {
        return 1.0;
    }
    let (mut low, mut high) = (MIN_LAW_BANDWIDTH_SCALE, 1.0);
    if variation(low) > budget_per_s {
        return low;
    }
    for _ in 0..50 {
        let mid = 0.5 * (low + high);
        if variation(mid) <= budget_per_s {
            low = mid;
        } else {
            high = mid;
        }
    }
    low
}

/// The expected command variation per second (channel limits) of `law`, whose estimate steps
/// by `steps` every `sample_interval_s` (see [`law_bandwidth_scale`]).
pub fn command_variation_per_s(
    steps: &SampleSteps,
    law: &LawWeights,
    sample_interval_s: f64,
) -> f64 {
    let gains = steps.std_of(&[law.position_gain, law.rate_gain, 0.0]);
    let compensation = law.compensation_share * steps.std_of(&[0.0, 0.0, 1.0]);
    let sigma = gains.hypot(compensation) * law.command_per_acceleration;
    (2.0 / std::f64::consts::PI).sqrt() * sigma / sample_interval_s
}

/// Where the disturbance estimate's own steps exceed the command-variation budget, a law may
/// vary its command this many times as much as they do (slowing the law cannot remove them):
/// chosen on the shipped suites against 1.5 and 3 (docs/results.md).
pub const LAW_SHARE_OVER_DISTURBANCE: f64 = 2.0;

/// The bandwidth ceiling of PID's and CFLC's measurement filter, rad/s: the top of the ADRC
/// range, so that only the sensors' noise sets its speed.
pub const PREFILTER_BANDWIDTH_RAD_S: f64 = 1000.0;

/// What a sensor suite makes of an ADRC law: its observers, its shaping stage's gains and the
/// factors on its closed-loop bandwidth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct AdrcSuite {
    pub observers: [Observer; CHANNELS],
    pub shaping: ShapingGains,
    /// Per channel the factor in `(0, 1]` on the law's closed-loop bandwidth (both poles).
    pub bandwidth_scale: [f64; CHANNELS],
}

/// What a sensor suite makes of PID or CFLC: the filter the law reads position and rate
/// through, and the factors on its closed-loop bandwidth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BaselineSuite {
    pub filter: Prefilter,
    /// Per channel the factor in `(0, 1]` on the law's closed-loop bandwidth (all its poles).
    pub bandwidth_scale: [f64; CHANNELS],
}

/// The design of an ADRC law under `sensing`: Kalman observers at the law's bandwidths `w_o`
/// (rad/s) and input gains `b0` on a loop of period `h` (s) with output limits `limits`; the
/// compensation and command filters and the jump smoothing; and the bandwidth factors that hold
/// the command budget and the Nyquist bound. `loop_gains[i]` are the law's `(p, d)` on the
/// position and rate errors in `q''` per unit, as it runs at rest.
pub(crate) fn adrc_suite(
    sensing: &Sensing,
    b0: &[f64; CHANNELS],
    w_o: &[f64; CHANNELS],
    h: f64,
    limits: &OutputLimits,
    loop_gains: &[(f64, f64); CHANNELS],
) -> AdrcSuite {
    let policy = &sensing.policy;
    let (observers, steps) = kalman_observers(sensing, b0, w_o, h, limits);
    let w = policy.compensation_bandwidth_rad_s;
    let compensation_gain = [if w > 0.0 { low_pass_gain(w, h) } else { 1.0 }; CHANNELS];
    let laws = std::array::from_fn(|i| {
        let (_, periods) = sample_interval(&sensing.info, i, h);
        let per_interval = 1.0 - (1.0 - compensation_gain[i]).powi(periods as i32);
        LawWeights {
            position_gain: loop_gains[i].0,
            rate_gain: loop_gains[i].1,
            compensation_share: compensation_step_share(per_interval),
            command_per_acceleration: sensing
                .acceleration_cost
                .map_or(1.0 / (b0[i] * limits.get(i)).abs(), |cost| cost[i]),
            natural_frequency_rad_s: loop_gains[i].0.abs().sqrt(),
        }
    });
    let bandwidth_scale = bandwidth_scales(sensing, h, &steps, &laws);
    let factor = policy.command_bandwidth_factor;
    let command_gain = std::array::from_fn(|i| {
        if factor > 0.0 {
            low_pass_gain(factor * loop_gains[i].1 * bandwidth_scale[i], h)
        } else {
            1.0
        }
    });
    AdrcSuite {
        observers: observers.map(Observer::Kalman),
        shaping: ShapingGains {
            jumps: jump_smoothing(sensing, h, &steps),
            compensation_gain,
            command_gain,
        },
        bandwidth_scale,
    }
}

/// The design of PID or CFLC under `sensing`: the measurement filter (Kalman observers at
/// [`PREFILTER_BANDWIDTH_RAD_S`], input gains `b0`, the jump smoothing) on a loop of period
/// `h` (s) with output limits `limits`, and the bandwidth factors that hold the command budget
/// and the Nyquist bound. `gains[i] = (kp, kd)` are the law's force gains on the position and
/// rate errors (N/m and N s/m, N m/rad and N m s/rad).
pub(crate) fn baseline_suite(
    sensing: &Sensing,
    b0: &[f64; CHANNELS],
    h: f64,
    limits: &OutputLimits,
    gains: &[(f64, f64); CHANNELS],
) -> BaselineSuite {
    let w_o = [PREFILTER_BANDWIDTH_RAD_S; CHANNELS];
    let (observers, steps) = kalman_observers(sensing, b0, &w_o, h, limits);
    let laws = std::array::from_fn(|i| LawWeights {
        position_gain: gains[i].0,
        rate_gain: gains[i].1,
        compensation_share: 0.0,
        command_per_acceleration: 1.0 / limits.get(i),
        natural_frequency_rad_s: (gains[i].0 * b0[i]).abs().sqrt(),
    });
    BaselineSuite {
        filter: Prefilter::new(
            observers.map(Observer::Kalman),
            jump_smoothing(sensing, h, &steps),
        ),
        bandwidth_scale: bandwidth_scales(sensing, h, &steps, &laws),
    }
}

/// Channel `i`'s sample interval on a loop of period `h` (s): in seconds and in periods.
fn sample_interval(info: &SensorInfo, i: usize, h: f64) -> (f64, u32) {
    let t = info.sample_interval_s[i].max(h);
    (t, (t / h).round().max(1.0) as u32)
}

/// One Kalman observer per channel at the bandwidth ceiling `w_o` (rad/s), input gain `b0`
/// and sample period `h` (s), its disturbance model sized by the output limit; and what a
/// fresh sample does to each once it has settled.
fn kalman_observers(
    sensing: &Sensing,
    b0: &[f64; CHANNELS],
    w_o: &[f64; CHANNELS],
    h: f64,
    limits: &OutputLimits,
) -> ([KalmanObserver; CHANNELS], [SampleSteps; CHANNELS]) {
    let observers: [KalmanObserver; CHANNELS] = std::array::from_fn(|i| {
        let noise = sensing
            .policy
            .channel_noise(&sensing.info, i, b0[i], limits.get(i));
        KalmanObserver::new(Leso::new(w_o[i], b0[i], h), noise)
    });
    let steps = std::array::from_fn(|i| {
        let (_, periods) = sample_interval(&sensing.info, i, h);
        observers[i].settled_sample_steps(periods)
    });
    (observers, steps)
}

/// How position jumps reach the laws ([`SensingPolicy::jump_time_s`]): a correction's step
/// beyond three standard deviations of the settled one, and at a start the gap from the
/// reference up to three standard deviations of a sample, over the policy's time constant.
fn jump_smoothing(sensing: &Sensing, h: f64, steps: &[SampleSteps; CHANNELS]) -> JumpSmoothing {
    let time_s = sensing.policy.jump_time_s;
    if time_s > 0.0 {
        JumpSmoothing::new(
            time_s,
            h,
            std::array::from_fn(|i| 3.0 * steps[i].std_of(&[1.0, 0.0, 0.0])),
            std::array::from_fn(|i| 3.0 * sensing.info.position_var(i).sqrt()),
        )
    } else {
        JumpSmoothing::off()
    }
}

/// Per channel, the factor on a law's closed-loop bandwidth that holds the command variation
/// its sensor's samples cause to the policy's budget ([`law_bandwidth_scale`]), for a law that
/// follows the estimate by `laws[i]`. Where the disturbance estimate's own steps, through the
/// compensation, already exceed the budget, the target is [`LAW_SHARE_OVER_DISTURBANCE`]
/// times those steps instead: slowing the law cannot remove them. Under the policy's
/// [`SensingPolicy::nyquist_bound`] the factor is also held to [`nyquist_scale`].
fn bandwidth_scales(
    sensing: &Sensing,
    h: f64,
    steps: &[SampleSteps; CHANNELS],
    laws: &[LawWeights; CHANNELS],
) -> [f64; CHANNELS] {
    let policy = &sensing.policy;
    let budget = policy.command_variation_budget_per_s;
    std::array::from_fn(|i| {
        let (t, _) = sample_interval(&sensing.info, i, h);
        let nyquist = if policy.nyquist_bound {
            nyquist_scale(laws[i].natural_frequency_rad_s, t)
        } else {
            1.0
        };
        if budget <= 0.0 {
            return nyquist;
        }
        let disturbance_only = command_variation_per_s(
            &steps[i],
            &LawWeights {
                position_gain: 0.0,
                rate_gain: 0.0,
                ..laws[i]
            },
            t,
        );
        let target = budget.max(LAW_SHARE_OVER_DISTURBANCE * disturbance_only);
        law_bandwidth_scale(&steps[i], &laws[i], t, target).min(nyquist)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info() -> SensorInfo {
        SensorInfo {
            noise_std: [0.0; CHANNELS],
            quantization: [0.0; CHANNELS],
            sample_interval_s: [1e-3; CHANNELS],
            rate_noise_std: [0.0; CHANNELS],
            rates_measured: true,
            latency_s: [0.0; CHANNELS],
        }
    }

    #[test]
    fn the_law_is_slowed_just_enough_to_keep_its_budget() {
        // Settled steps of a 4 Hz fix of 5 cm with a 5 mm/s rate sample, a stiff x loop.
        let noise = ChannelNoise {
            position_var: 0.05 * 0.05,
            rate_var: Some(0.005 * 0.005),
            disturbance_psd: 0.04,
            disturbance_scale: 3.0,
            latency_s: 0.0,
        };
        let observer = KalmanObserver::new(Leso::new(500.0, 0.01, 1e-3), noise);
        let steps = observer.settled_sample_steps(250);
        let (p, d, b0, t, limit) = (400.0, 40.0, 0.01, 0.25, 1000.0);
        let law = LawWeights {
            position_gain: p,
            rate_gain: d,
            compensation_share: 1.0,
            command_per_acceleration: 1.0 / (b0 * limit),
            natural_frequency_rad_s: p.sqrt(),
        };
        let variation = |a: f64| {
            let scaled = LawWeights {
                position_gain: a * a * p,
                rate_gain: a * d,
                ..law
            };
            command_variation_per_s(&steps, &scaled, t)
        };
        let full = variation(1.0);
        assert!(full > 0.5, "the stiff loop exceeds the budget: {full}");
        let a = law_bandwidth_scale(&steps, &law, t, 0.5);
        assert!(a < 1.0 && a > MIN_LAW_BANDWIDTH_SCALE, "{a}");
        assert!((variation(a) - 0.5).abs() < 1e-6, "{}", variation(a));
        // A budget the loop already keeps leaves it as tuned; none at all too.
        assert_eq!(law_bandwidth_scale(&steps, &law, t, 2.0 * full), 1.0);
        assert_eq!(law_bandwidth_scale(&steps, &law, t, 0.0), 1.0);
    }

    #[test]
    fn the_compensation_share_is_the_filtered_steps_spread() {
        use rand::{RngExt, SeedableRng};
        // White steps of unit spread, one per interval, through `y += alpha (z - y)`.
        let alpha = 0.06;
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(0x9e37_79b9_7f4a_7c15);
        let mut uniform = move || rng.random_range(-0.5..0.5);
        let (mut z, mut y, mut sum_sq) = (0.0, 0.0, 0.0);
        let n = 200_000;
        for _ in 0..n {
            // Uniform on [-0.5, 0.5] has variance 1/12.
            z += uniform() * 12.0_f64.sqrt();
            let step = alpha * (z - y);
            y += step;
            sum_sq += step * step;
        }
        let measured = (sum_sq / n as f64).sqrt();
        let share = compensation_step_share(alpha);
        assert!((measured / share - 1.0).abs() < 0.02, "{measured} {share}");
        assert_eq!(compensation_step_share(1.0), 1.0);
    }

    #[test]
    fn a_light_channels_acceleration_costs_what_it_moves_everywhere() {
        let mut m = [[0.0; CHANNELS]; CHANNELS];
        for (i, row) in m.iter_mut().enumerate() {
            row[i] = 2.0;
        }
        m[3][8] = 0.5;
        m[8][3] = 0.5;
        let mut heavier = m;
        heavier[8][8] = 4.0;
        let limits = [100.0; CHANNELS];
        let cost = acceleration_costs(&[m, heavier], &limits);
        assert!((cost[8] - (4.0 + 0.5) / 100.0).abs() < 1e-12, "{}", cost[8]);
        assert!((cost[0] - 2.0 / 100.0).abs() < 1e-12);
    }

    /// One tick of [`pd_run`]: the observer's `z3`, the compensation the law was handed, the
    /// law's command, the command applied before it and the one the shaping stage gave.
    struct PdTick {
        z3: f64,
        compensation: f64,
        law: f64,
        applied: f64,
        commanded: f64,
    }

    /// A double integrator under a constant disturbance of 2, started at `y0` and held at the
    /// origin by a PD law that cancels what the shaping stage hands it, under `policy`; returns the
    /// factor the budget put on the law and channel 0's ticks.
    fn pd_run(policy: SensingPolicy, y0: f64) -> (f64, Vec<PdTick>) {
        use crate::adrc::{PdBlocks, Shaping};
        use crate::Measurement;
        let h = 1e-3;
        let sensing = Sensing {
            info: SensorInfo {
                quantization: [1e-6; CHANNELS],
                rate_noise_std: [1e-4; CHANNELS],
                ..info()
            },
            policy,
            acceleration_cost: None,
        };
        let limits = OutputLimits::new([100.0; CHANNELS]).unwrap();
        let gains = (100.0, 20.0);
        let suite = adrc_suite(
            &sensing,
            &[1.0; CHANNELS],
            &[300.0; CHANNELS],
            h,
            &limits,
            &[gains; CHANNELS],
        );
        let mut shaping = Shaping::new(&suite.shaping);
        let mut blocks = PdBlocks::new(suite.observers, gains);
        let (mut y, mut v, mut u) = (y0, 0.0, [0.0; CHANNELS]);
        shaping.reset(
            &mut blocks,
            &Measurement::next([y; CHANNELS], [v; CHANNELS]),
            &u,
        );
        let mut trace = Vec::new();
        for _ in 0..3000 {
            let measurement = Measurement::next([y; CHANNELS], [v; CHANNELS]);
            let reference = crate::reference::ReferenceSample::default();
            let out = shaping
                .step(&mut blocks, &limits, &measurement, &reference, &u)
                .unwrap();
            let (seen, law) = blocks.seen;
            trace.push(PdTick {
                z3: out.diagnostics.z3[0],
                compensation: seen[2],
                law,
                applied: u[0],
                commanded: out.u[0],
            });
            u = out.u;
            // The plant: y'' = u + disturbance over one period.
            let a = u[0] + 2.0;
            y += h * v + 0.5 * h * h * a;
            v += h * a;
        }
        (suite.bandwidth_scale[0], trace)
    }

    /// [`pd_run`] from the origin with the compensation at `compensation_bandwidth_rad_s`:
    /// per tick the observer's `z3` and the law's.
    fn compensated_run(compensation_bandwidth_rad_s: f64) -> Vec<(f64, f64)> {
        let policy = SensingPolicy {
            compensation_bandwidth_rad_s,
            ..SensingPolicy::default()
        };
        let (_, trace) = pd_run(policy, 0.0);
        trace.iter().map(|t| (t.z3, t.compensation)).collect()
    }

    #[test]
    fn under_a_suite_the_laws_cancel_a_low_passed_disturbance_estimate() {
        let w = 30.0;
        let alpha = 1.0 - (-w * 1e-3_f64).exp();
        let filtered = compensated_run(w);
        for pair in filtered.windows(2) {
            let ((_, before), (z3, after)) = (pair[0], pair[1]);
            assert!((after - (before + alpha * (z3 - before))).abs() < 1e-12);
        }
        // The loop still settles on the disturbance: the observer sees the applied input, so
        // what the filter leaves uncancelled is estimated too.
        let &(z3, law) = filtered.last().unwrap();
        assert!(
            (z3 - 2.0).abs() < 0.02 && (law - 2.0).abs() < 0.02,
            "{z3} {law}"
        );
        // Half-way there the law still lags the estimate; unfiltered it never does.
        let (z3, law) = filtered[20];
        assert!(law.abs() < 0.8 * z3.abs(), "{z3} {law}");
        assert!(compensated_run(0.0).iter().all(|(z3, law)| z3 == law));
    }

    #[test]
    fn under_a_suite_the_command_closes_its_share_of_the_gap_from_the_applied_one() {
        let policy = SensingPolicy::default();
        let (a, trace) = pd_run(policy, 0.1);
        let w = policy.command_bandwidth_factor * 20.0 * a;
        let gain = 1.0 - (-w * 1e-3_f64).exp();
        assert!(gain > 0.0 && gain < 1.0, "{gain}");
        for t in &trace {
            let expected = t.applied + gain * (t.law - t.applied);
            assert!(
                (t.commanded - expected).abs() < 1e-9,
                "{} {expected}",
                t.commanded
            );
        }
        // The loop settles on the disturbance and the start's offset all the same.
        let last = trace.last().unwrap();
        assert!(
            (last.commanded + 2.0).abs() < 0.02 && (last.law + 2.0).abs() < 0.02,
            "{}",
            last.law
        );
        // Off, the shaping stage gives the law's command itself.
        let off = SensingPolicy {
            command_bandwidth_factor: 0.0,
            ..policy
        };
        let (_, trace) = pd_run(off, 0.1);
        assert!(trace.iter().all(|t| t.law == t.commanded));
    }

    #[test]
    fn a_law_faster_than_its_fixes_nyquist_frequency_is_slowed_to_it() {
        // 4 Hz fixes: Nyquist at 4 pi rad/s.
        let t = 0.25;
        let nyquist = std::f64::consts::PI / t;
        assert_eq!(nyquist_scale(0.5 * nyquist, t), 1.0);
        assert_eq!(nyquist_scale(nyquist, t), 1.0);
        let a = nyquist_scale(2.0 * nyquist, t);
        assert!((a - 0.5).abs() < 1e-15, "{a}");
        // Every tick, no tuned loop comes near it.
        assert_eq!(nyquist_scale(500.0, 1e-3), 1.0);
        assert_eq!(nyquist_scale(0.0, t), 1.0);
    }
}
