//! Step 6, speed: how fast the simulation runs when nothing waits for the clock, against the
//! speed targets, next to the compute rows' targets on their p50.
//!
//! - in process: Task I with each law's shipped gains, `report.json`'s `sim_wall_s` (the
//!   simulation alone, set-up included, figures excluded), the median of [`INPROCESS_REPEATS`]
//!   runs per law; the target holds for the slowest law;
//! - lockstep over IPC: Task I with FSMADRC, the real `auvms-controller` and `auvms-plant`
//!   processes, simulated time over the wall time from the first tick to the last;
//! - the sweep: [`SWEEP_SEEDS`] draws of Task I per law, the six laws with their shipped gains
//!   (300 runs), on rayon's pool over every core, wall time.
//!
//! Throughput on a shared VM moves with the other jobs on the host like every figure here;
//! the compute rows measured in the same run are the yardstick to read these against.

use std::path::Path;
use std::time::Instant;

use auvms_control::config::ControllerKind;
use auvms_scenario::load_scenario;
use serde::Serialize;

use auvms_eval::selection::{GainSet, RunEntry};
use auvms_eval::timing::Mode;
use auvms_experiments::{configs, inprocess, sweep};
use auvms_runner::{ipc, RunError, TraceSource};

/// The scenario every speed figure runs.
const SCENARIO: &str = "task1";
/// In-process runs per law; the figure is their median.
const INPROCESS_REPEATS: usize = 3;
/// Sweep draws per law.
const SWEEP_SEEDS: usize = 50;

/// Which side of its limit a figure must stay on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Bound {
    AtMost,
    AtLeast,
}

/// A figure's target: `bound` of `limit`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SpeedTarget {
    pub bound: Bound,
    pub limit: f64,
    pub met: bool,
}

impl SpeedTarget {
    pub fn new(value: f64, bound: Bound, limit: f64) -> Self {
        let met = match bound {
            Bound::AtMost => value <= limit,
            Bound::AtLeast => value >= limit,
        };
        Self { bound, limit, met }
    }
}

/// One row of `bench.json`'s `speed`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpeedFigure {
    pub id: String,
    pub label: String,
    pub value: f64,
    /// `us`, `x real time` or `s`.
    pub unit: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target: Option<SpeedTarget>,
}

impl SpeedFigure {
    pub fn new(id: &str, label: &str, value: f64, unit: &'static str) -> Self {
        Self {
            id: id.to_owned(),
            label: label.to_owned(),
            value,
            unit,
            target: None,
        }
    }

    pub fn with_target(mut self, bound: Bound, limit: f64) -> Self {
        self.target = Some(SpeedTarget::new(self.value, bound, limit));
        self
    }
}

/// Why a speed run could not be made.
#[derive(Debug, thiserror::Error)]
pub enum SpeedError {
    #[error("{SCENARIO}: {0}")]
    Config(#[from] auvms_config::ConfigError),
    #[error(transparent)]
    Run(#[from] RunError),
    #[error(transparent)]
    InProcess(#[from] inprocess::RunFailed),
}

/// The in-process, lockstep and sweep figures; the lockstep run's files go under `out`.
pub fn run(out: &Path) -> Result<Vec<SpeedFigure>, SpeedError> {
    let scenario = load_scenario(SCENARIO)?;
    let model = plant_sim::default_model();
    let mut figures = Vec::new();

    let mut slowest = f64::INFINITY;
    for kind in ControllerKind::ALL {
        let config = configs::for_run(kind, &model, &scenario)?;
        let mut factors = Vec::with_capacity(INPROCESS_REPEATS);
        for _ in 0..INPROCESS_REPEATS {
            let trace = inprocess::run(&model, &scenario, &config)?;
            factors.push(scenario.duration_s / trace.sim_wall_s);
        }
        factors.sort_by(f64::total_cmp);
        let median = factors[factors.len() / 2];
        slowest = slowest.min(median);
        figures.push(SpeedFigure::new(
            &format!("inprocess_{kind}"),
            &format!("in process, Task I, {kind}"),
            median,
            "x real time",
        ));
    }
    figures.push(
        SpeedFigure::new(
            "inprocess_slowest",
            "in process, Task I, slowest law",
            slowest,
            "x real time",
        )
        .with_target(Bound::AtLeast, 300.0),
    );

    let entry = RunEntry::new(ControllerKind::Fsmadrc.name(), GainSet::Tuned);
    let lockstep_out = out.join("lockstep");
    std::fs::create_dir_all(&lockstep_out).map_err(|source| RunError::Io {
        path: lockstep_out.clone(),
        source,
    })?;
    let mut source = ipc::Source::new(
        &model,
        Mode::Lockstep,
        &lockstep_out,
        &[],
        ipc::Via::Iceoryx2,
    )?;
    let trace = source.run(&entry, &scenario, &|_| {})?;
    figures.push(
        SpeedFigure::new(
            "lockstep_fsmadrc",
            "lockstep over IPC, Task I, fsmadrc",
            scenario.duration_s / trace.sim_wall_s,
            "x real time",
        )
        .with_target(Bound::AtLeast, 100.0),
    );

    let samples = sweep::samples(SWEEP_SEEDS, scenario.seed);
    let draws: Vec<(usize, &sweep::Sample)> = samples.iter().enumerate().collect();
    let started = Instant::now();
    let mut runs = 0;
    for kind in ControllerKind::ALL {
        let config = configs::for_run(kind, &model, &scenario)?;
        runs += sweep::run_draws(&model, &scenario, &config, &draws).len();
    }
    figures.push(
        SpeedFigure::new(
            "sweep",
            &format!(
                "sweep, {runs} runs of Task I, {} threads",
                rayon::current_num_threads()
            ),
            started.elapsed().as_secs_f64(),
            "s",
        )
        .with_target(Bound::AtMost, 5.0),
    );
    Ok(figures)
}
