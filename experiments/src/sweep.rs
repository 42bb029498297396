//! `auvms sweep`: Monte Carlo over the current's seed, the payload mass (+-50%), the
//! controller's b0 estimates (+-20% per channel) and the plant's model against the
//! controller's nominal copy (vehicle mass and inertia +-10%, each link's mass +-20%, hull drag,
//! damping and added-inertia coefficients and the links' added mass +-20%), in parallel over
//! all cores, on in-process runs. Per controller it prints the mean and the 95th percentile of
//! every metric, and per pair of controllers how many draws the one beats the other
//! ([`wins`]).
//!
//! The mass and b0 factors come from a Halton sequence (one prime base per dimension) rather
//! than a random generator: the same samples every time, and they cover the box more evenly
//! than random draws of the same count. The model and sensor factors are random draws, each
//! on its own stream of the sample's seed (`auvms_scenario::random`): Halton points in the
//! higher prime bases needed for nine more dimensions are nearly collinear over a few dozen
//! draws, which would move those factors together.
//!
//! The controller's config (its b0 in particular) is computed from the nominal model; only
//! the plant runs the perturbed one, as a real vehicle differs from its model.
//!
//! A scenario with a sensor suite (`[sensors]`) also draws the suite: every noise of the
//! suite (position, bias walk, quantization, rate) scaled by one factor and every sensor's
//! rate by another, each log-uniform in `[1/S, S]` ([`SENSOR_SPREAD`]). The controller is told
//! the drawn suite, as it reads a scenario's: the draws are a family of suites, not a sensor
//! that differs from its datasheet.

use auvms_control::config::ControllerConfig;
use auvms_scenario::random::{self, Stream};
use auvms_scenario::Scenario;
use ipc_types::CHANNELS;
use plant_sim::params::ModelParams;
use rand_distr::{Distribution, StandardUniform};
use rayon::prelude::*;
use serde::Serialize;

use auvms_eval::kinematics::EndEffector;
use auvms_eval::metrics::{self, Metrics, PhaseName};
use auvms_eval::report::short;
use auvms_eval::trace::Trace;

use crate::inprocess;

/// Relative payload-mass range: the mass is scaled by a factor in `[1 - M, 1 + M]`.
pub const PAYLOAD_MASS_SPREAD: f64 = 0.5;
/// Relative b0 error range: each channel's b0 is scaled by a factor in `[1 - B, 1 + B]`.
pub const B0_SPREAD: f64 = 0.2;

/// Relative range of the vehicle's mass and inertia (scaled together).
pub const VEHICLE_MASS_SPREAD: f64 = 0.1;
/// Relative range of each link's mass and of the hydrodynamic coefficients.
pub const MODEL_COEFFICIENT_SPREAD: f64 = 0.2;

/// The sensor suite's noise and rates are each scaled by a factor in `[1/S, S]`,
/// log-uniform.
pub const SENSOR_SPREAD: f64 = 2.0;

/// The first ten primes: one Halton base per sampled dimension (payload mass, nine b0s).
const PRIMES: [u64; 10] = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29];

/// One sweep sample's scenario (its seed, payload masses and, if it has one, sensor suite)
/// and config (b0); the plant's model is `sample.model` applied to the nominal one.
pub fn perturbed(
    scenario: &Scenario,
    config: &ControllerConfig,
    sample: &Sample,
) -> (Scenario, ControllerConfig) {
    let mut scenario = scenario.clone();
    scenario.seed = sample.seed;
    for p in &mut scenario.payload {
        p.mass_kg *= sample.payload_mass_factor;
    }
    if let Some(spec) = &scenario.sensors {
        scenario.sensors = Some(sample.sensors.apply(spec));
    }
    let mut config = config.clone();
    for (b, f) in config.b0.iter_mut().zip(sample.b0_factor) {
        *b *= f;
    }
    (scenario, config)
}

/// Runs `config` in process on each draw of `draws` (`(index, sample)`), in parallel over
/// rayon's pool, and returns each draw's index with its metrics: `None` for a run that
/// diverged (the controller put it in SAFE, its states refused). `config` and `model` are the
/// nominal ones; each draw perturbs them ([`perturbed`], [`Sample::model`]).
pub fn run_draws(
    model: &ModelParams,
    scenario: &Scenario,
    config: &ControllerConfig,
    draws: &[(usize, &Sample)],
) -> Vec<(usize, Option<Metrics>)> {
    run_draws_with(model, scenario, config, draws, inprocess::run)
}

/// [`run_draws`] with another in-process runner `run` of a model, scenario and config (for
/// comparing set-ups over the sweep's draws).
pub fn run_draws_with<E>(
    model: &ModelParams,
    scenario: &Scenario,
    config: &ControllerConfig,
    draws: &[(usize, &Sample)],
    run: impl Fn(&ModelParams, &Scenario, &ControllerConfig) -> Result<Trace, E> + Sync,
) -> Vec<(usize, Option<Metrics>)> {
    let end_effector = EndEffector::new(model);
    let fk = |q: &[f64; CHANNELS]| end_effector.position_ned_m(q);
    draws
        .par_iter()
        .map(|&(j, sample)| {
            let (scenario, config) = perturbed(scenario, config, sample);
            let plant_model = sample.model.apply(model);
            let metrics = run(&plant_model, &scenario, &config)
                .ok()
                .filter(|trace| !trace.went_safe())
                .map(|trace| {
                    metrics::compute(&trace, &scenario.actuator_limits, &fk, &scenario.payload)
                });
            (j, metrics)
        })
        .collect()
}

/// One Monte Carlo sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sample {
    /// Seed of the run's random processes and of this sample's model and sensor factors.
    pub seed: u64,
    /// Scale of every payload's mass.
    pub payload_mass_factor: f64,
    /// Scale of the controller's b0 per channel (its estimate error).
    pub b0_factor: [f64; CHANNELS],
    /// How the plant's model differs from the controller's nominal one.
    pub model: ModelFactors,
    /// How the sensor suite differs from the scenario's (used only when it has one).
    pub sensors: SensorFactors,
}

/// Scales of a scenario's sensor suite in one draw (1 is the scenario's suite).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SensorFactors {
    /// Every noise: `noise_std`, `bias_walk_std`, `quantization`, `rate_noise_std`.
    pub noise: f64,
    /// Every sensor's `rate_hz` (a sensor that measures every tick stays so).
    pub rate: f64,
}

impl SensorFactors {
    /// `spec` with these scales applied.
    pub fn apply(&self, spec: &auvms_scenario::SensorSpec) -> auvms_scenario::SensorSpec {
        let mut s = spec.clone();
        for values in [
            &mut s.noise_std,
            &mut s.bias_walk_std,
            &mut s.quantization,
            &mut s.rate_noise_std,
        ] {
            for v in values.iter_mut() {
                *v *= self.noise;
            }
        }
        for rate in &mut s.rate_hz {
            *rate = (*rate * self.rate).min(auvms_scenario::MAX_SENSOR_RATE_HZ);
        }
        s
    }

    /// The factors of the sample of `seed`, on its [`Stream::DrawSensors`].
    fn draw(seed: u64) -> Self {
        let mut rng = random::stream(seed, Stream::DrawSensors);
        let mut next = || {
            let unit: f64 = StandardUniform.sample(&mut rng);
            SENSOR_SPREAD.powf(2.0 * unit - 1.0)
        };
        Self {
            noise: next(),
            rate: next(),
        }
    }
}

/// Scales of the plant's model parameters in one draw (1 is the nominal model).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ModelFactors {
    /// Vehicle mass and inertia tensor (the displaced volume stays: the vehicle is no
    /// longer neutral).
    pub vehicle_mass: f64,
    /// Each link's mass, base to end effector.
    pub link_mass: [f64; 3],
    /// The hull's quadratic drag coefficient.
    pub hull_drag: f64,
    /// The hull's linear damping (its time constants scale by the inverse).
    pub hull_linear_damping: f64,
    /// The roll and pitch damping ratios.
    pub roll_pitch_damping: f64,
    /// The hull's added roll inertia ratio.
    pub roll_added_inertia: f64,
    /// The links' axial added-mass ratio.
    pub link_added_mass: f64,
}

impl ModelFactors {
    /// `model` with these scales applied.
    pub fn apply(&self, model: &ModelParams) -> ModelParams {
        let mut m = model.clone();
        let v = &mut m.vehicle;
        v.mass_kg *= self.vehicle_mass;
        for row in &mut v.inertia_kg_m2 {
            for value in row {
                *value *= self.vehicle_mass;
            }
        }
        v.drag_coefficient *= self.hull_drag;
        for t in &mut v.linear_damping_time_constants_s {
            *t /= self.hull_linear_damping;
        }
        for r in &mut v.roll_pitch_damping_ratios {
            *r *= self.roll_pitch_damping;
        }
        v.roll_added_inertia_ratio *= self.roll_added_inertia;
        for (link, f) in m.arm.links.iter_mut().zip(self.link_mass) {
            link.mass_kg *= f;
            link.axial_added_mass_ratio *= self.link_added_mass;
        }
        m
    }

    /// The factors of the sample of `seed`, on its [`Stream::DrawModel`]: each uniform in its
    /// range.
    fn draw(seed: u64) -> Self {
        let mut rng = random::stream(seed, Stream::DrawModel);
        let mut next = |range: f64| {
            let unit: f64 = StandardUniform.sample(&mut rng);
            1.0 + range * (2.0 * unit - 1.0)
        };
        Self {
            vehicle_mass: next(VEHICLE_MASS_SPREAD),
            link_mass: [
                next(MODEL_COEFFICIENT_SPREAD),
                next(MODEL_COEFFICIENT_SPREAD),
                next(MODEL_COEFFICIENT_SPREAD),
            ],
            hull_drag: next(MODEL_COEFFICIENT_SPREAD),
            hull_linear_damping: next(MODEL_COEFFICIENT_SPREAD),
            roll_pitch_damping: next(MODEL_COEFFICIENT_SPREAD),
            roll_added_inertia: next(MODEL_COEFFICIENT_SPREAD),
            link_added_mass: next(MODEL_COEFFICIENT_SPREAD),
        }
    }
}

/// Radical inverse of `index` in `base`, in [0, 1).
fn halton(mut index: u64, base: u64) -> f64 {
    let mut result = 0.0;
    let mut f = 1.0;
    while index > 0 {
        f /= base as f64;
        result += f * (index % base) as f64;
        index /= base;
    }
    result
}

/// `count` samples; sample j uses seed `base_seed + j` and Halton point j + 1 (point 0 is the
/// all-zero corner).
pub fn samples(count: usize, base_seed: u64) -> Vec<Sample> {
    (0..count as u64)
        .map(|j| {
            let spread =
                |dim: usize, range: f64| 1.0 + range * (2.0 * halton(j + 1, PRIMES[dim]) - 1.0);
            let seed = base_seed.wrapping_add(j);
            Sample {
                seed,
                payload_mass_factor: spread(0, PAYLOAD_MASS_SPREAD),
                b0_factor: std::array::from_fn(|i| spread(i + 1, B0_SPREAD)),
                model: ModelFactors::draw(seed),
                sensors: SensorFactors::draw(seed),
            }
        })
        .collect()
}

/// Mean and 95th percentile of one metric over the samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    pub mean: f64,
    pub p95: f64,
}

impl Spread {
    /// Nearest-rank 95th percentile.
    pub fn of(values: &[f64]) -> Self {
        if values.is_empty() {
            return Self {
                mean: 0.0,
                p95: 0.0,
            };
        }
        let mut sorted = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        let rank = ((0.95 * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
        Self {
            mean: values.iter().sum::<f64>() / values.len() as f64,
            p95: sorted[rank - 1],
        }
    }
}

/// A metric by its `report.json` name, and how to read it (`None`: the run has no such
/// value, e.g. a phase its scenario lacks).
pub type NamedMetric = (&'static str, fn(&Metrics) -> Option<f64>);

/// The rms errors of `phase` in a run, if it has that phase.
fn phase_of(m: &Metrics, phase: PhaseName) -> Option<&metrics::Phase> {
    m.phases.iter().find(|p| p.phase == phase)
}

/// The metrics summarised by a sweep: every scalar of [`Metrics`], the phases' errors named
/// `phase.metric`.
pub const SWEPT_METRICS: [NamedMetric; 24] = [
    ("tracking_cost", |m| Some(m.tracking_cost)),
    ("rms_pos_error_m", |m| Some(m.rms_pos_error_m)),
    ("max_pos_error_m", |m| Some(m.max_pos_error_m)),
    ("rms_att_error_rad", |m| Some(m.rms_att_error_rad)),
    ("rms_joint_error_rad", |m| Some(m.rms_joint_error_rad)),
    ("max_joint_error_rad", |m| Some(m.max_joint_error_rad)),
    ("rms_ee_error_m", |m| Some(m.rms_ee_error_m)),
    ("energy_j", |m| Some(m.energy_j)),
    ("electrical_energy_j", |m| Some(m.electrical_energy_j)),
    ("effort_n2s", |m| Some(m.effort_n2s)),
    ("command_variation", |m| Some(m.command_variation)),
    ("saturated_fraction", |m| Some(m.saturated_fraction)),
    ("tuner_activity", |m| m.tuner_activity),
    ("before_pickup.rms_pos_error_m", |m| {
        phase_of(m, PhaseName::BeforePickup).map(|p| p.rms_pos_error_m)
    }),
    ("before_pickup.rms_joint_error_rad", |m| {
        phase_of(m, PhaseName::BeforePickup).map(|p| p.rms_joint_error_rad)
    }),
    ("before_pickup.rms_ee_error_m", |m| {
        phase_of(m, PhaseName::BeforePickup).map(|p| p.rms_ee_error_m)
    }),
    ("held.rms_pos_error_m", |m| {
        phase_of(m, PhaseName::Held).map(|p| p.rms_pos_error_m)
    }),
    ("held.rms_joint_error_rad", |m| {
        phase_of(m, PhaseName::Held).map(|p| p.rms_joint_error_rad)
    }),
    ("held.rms_ee_error_m", |m| {
        phase_of(m, PhaseName::Held).map(|p| p.rms_ee_error_m)
    }),
    ("after_dropoff.rms_pos_error_m", |m| {
        phase_of(m, PhaseName::AfterDropoff).map(|p| p.rms_pos_error_m)
    }),
    ("after_dropoff.rms_joint_error_rad", |m| {
        phase_of(m, PhaseName::AfterDropoff).map(|p| p.rms_joint_error_rad)
    }),
    ("after_dropoff.rms_ee_error_m", |m| {
        phase_of(m, PhaseName::AfterDropoff).map(|p| p.rms_ee_error_m)
    }),
    // A scenario without payload has one phase, the whole run: its errors are the run's.
    ("no_payload.rms_joint_error_rad", |m| {
        phase_of(m, PhaseName::NoPayload).map(|p| p.rms_joint_error_rad)
    }),
    ("no_payload.rms_ee_error_m", |m| {
        phase_of(m, PhaseName::NoPayload).map(|p| p.rms_ee_error_m)
    }),
];

/// The metrics the wins matrix compares on: the tracking cost and each error.
pub const WIN_METRICS: [NamedMetric; 5] = [
    ("tracking_cost", |m| Some(m.tracking_cost)),
    ("rms_pos_error_m", |m| Some(m.rms_pos_error_m)),
    ("rms_att_error_rad", |m| Some(m.rms_att_error_rad)),
    ("rms_joint_error_rad", |m| Some(m.rms_joint_error_rad)),
    ("rms_ee_error_m", |m| Some(m.rms_ee_error_m)),
];

/// One controller's sweep result: per metric, mean and p95 over its finite runs (`None` when
/// no run has the metric); plus how many runs diverged.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControllerSweep {
    pub controller: String,
    pub runs: usize,
    pub diverged: usize,
    pub metrics: Vec<(String, Option<Spread>)>,
}

/// Summarises the finite runs of one controller.
pub fn summarise(controller: &str, results: &[Option<Metrics>]) -> ControllerSweep {
    let finite: Vec<&Metrics> = results.iter().flatten().collect();
    ControllerSweep {
        controller: controller.into(),
        runs: results.len(),
        diverged: results.len() - finite.len(),
        metrics: SWEPT_METRICS
            .iter()
            .map(|(name, pick)| {
                let values: Vec<f64> = finite.iter().filter_map(|m| pick(m)).collect();
                let spread = (!values.is_empty()).then(|| Spread::of(&values));
                (name.to_string(), spread)
            })
            .collect(),
    }
}

/// How often each controller beat each other one on one metric, draw by draw.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Wins {
    pub metric: String,
    /// Row and column order.
    pub controllers: Vec<String>,
    /// `counts[a][b]`: draws in which `a` did strictly better than `b` (lower value), or `a`
    /// ran and `b` diverged.
    pub counts: Vec<Vec<usize>>,
}

/// The wins matrices of a sweep, one per [`WIN_METRICS`] entry; `results` holds each
/// controller's runs in draw order (the same draws for every controller).
pub fn wins(results: &[(String, Vec<Option<Metrics>>)]) -> Vec<Wins> {
    let beats = |a: &Option<Metrics>, b: &Option<Metrics>, pick: fn(&Metrics) -> Option<f64>| match (
        a.as_ref().and_then(pick),
        b.as_ref().and_then(pick),
    ) {
        (Some(x), Some(y)) => x < y,
        (Some(_), None) => true,
        _ => false,
    };
    WIN_METRICS
        .iter()
        .map(|(name, pick)| Wins {
            metric: name.to_string(),
            controllers: results.iter().map(|(c, _)| c.clone()).collect(),
            counts: results
                .iter()
                .map(|(_, a)| {
                    results
                        .iter()
                        .map(|(_, b)| a.iter().zip(b).filter(|(x, y)| beats(x, y, *pick)).count())
                        .collect()
                })
                .collect(),
        })
        .collect()
}

/// A wins matrix in Markdown: row beats column in that many draws.
pub fn wins_table(w: &Wins) -> String {
    let mut out = format!("| {} (row beats column) |", w.metric);
    for c in &w.controllers {
        out.push_str(&format!(" {c} |"));
    }
    out.push_str("\n|---|");
    out.push_str(&"---:|".repeat(w.controllers.len()));
    out.push('\n');
    for (a, row) in w.controllers.iter().zip(&w.counts) {
        out.push_str(&format!("| {a} |"));
        for (b, n) in w.controllers.iter().zip(row) {
            if a == b {
                out.push_str(" - |");
            } else {
                out.push_str(&format!(" {n} |"));
            }
        }
        out.push('\n');
    }
    out
}

/// The sweep table in Markdown: one row per metric (those some controller has), one column
/// per controller, `mean / p95`; the first rows say how many runs each had and how many
/// diverged.
pub fn table(sweeps: &[ControllerSweep]) -> String {
    let mut out = String::from("| metric (mean / p95) |");
    for s in sweeps {
        out.push_str(&format!(" {} |", s.controller));
    }
    out.push_str("\n|---|");
    out.push_str(&"---:|".repeat(sweeps.len()));
    out.push('\n');
    out.push_str("| runs |");
    for s in sweeps {
        out.push_str(&format!(" {} |", s.runs));
    }
    out.push_str("\n| diverged |");
    for s in sweeps {
        out.push_str(&format!(" {} |", s.diverged));
    }
    out.push('\n');
    for (m, (name, _)) in SWEPT_METRICS.iter().enumerate() {
        if sweeps.iter().all(|s| s.metrics[m].1.is_none()) {
            continue;
        }
        out.push_str(&format!("| {name} |"));
        for s in sweeps {
            match s.metrics[m].1 {
                Some(spread) => out.push_str(&format!(
                    " {} / {} |",
                    short(spread.mean),
                    short(spread.p95)
                )),
                None => out.push_str(" - |"),
            }
        }
        out.push('\n');
    }
    out
}
