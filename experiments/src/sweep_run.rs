//! One whole `auvms sweep`: the draws, every controller's runs on them (all draws, or one
//! shard's), the digest that ties a shard to its sweep, and the printed summary, the table
//! with the wins matrices or the JSON, which depends only on the draws' results (the same for
//! a sharded sweep merged and an unsharded one) and its timing.

use std::time::Instant;

use auvms_config::ConfigError;
use auvms_eval::metrics::Metrics;
use auvms_eval::selection::RunEntry;
use auvms_scenario::Scenario;
use plant_sim::ModelParams;

use crate::shard::{self, ControllerDraws, Shard, ShardFile};
use crate::{configs, sweep};

/// Why a sweep could not run.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    #[error("{0}")]
    Config(#[from] ConfigError),
    #[error("writing the sweep's inputs for its digest: {0}")]
    Toml(#[from] toml::ser::Error),
    #[error("writing the sweep's draws for its digest: {0}")]
    Json(#[from] serde_json::Error),
}

/// Every controller's runs of one sweep (or of one shard of it).
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    pub task: String,
    /// Draws of the whole sweep, per controller.
    pub seeds: usize,
    pub base_seed: u64,
    /// Of the inputs that decide the results ([`shard::digest`]).
    pub digest: String,
    /// Draws each controller ran here (all of them without a shard).
    pub draws_run: usize,
    pub wall_time_s: f64,
    /// Each controller's `(draw, metrics)` in draw order.
    pub controllers: Vec<ControllerDraws>,
}

/// Runs `seeds` draws of `scenario` (or only `shard`'s) for each of `entries`, each with its
/// config from the nominal `model` (b0 included); the plant runs each draw's perturbed model.
pub fn run(
    model: &ModelParams,
    scenario: &Scenario,
    entries: &[RunEntry],
    seeds: usize,
    shard: Option<Shard>,
) -> Result<Sweep, SweepError> {
    let samples = sweep::samples(seeds, scenario.seed);
    let owned: Vec<(usize, &sweep::Sample)> = samples
        .iter()
        .enumerate()
        .filter(|(j, _)| shard.is_none_or(|s| s.owns(*j)))
        .collect();
    let started = Instant::now();
    let mut digest_parts = vec![
        toml::to_string(scenario)?,
        toml::to_string(model)?,
        serde_json::to_string(&samples)?,
    ];
    let mut controllers = Vec::with_capacity(entries.len());
    for entry in entries {
        let config = configs::for_entry(entry, model, scenario, None)?;
        digest_parts.push(toml::to_string(&config)?);
        controllers.push(ControllerDraws {
            controller: entry.label(),
            draws: sweep::run_draws(model, scenario, &config, &owned),
        });
    }
    Ok(Sweep {
        task: scenario.name.clone(),
        seeds,
        base_seed: scenario.seed,
        digest: shard::digest(&digest_parts),
        draws_run: owned.len(),
        wall_time_s: started.elapsed().as_secs_f64(),
        controllers,
    })
}

impl Sweep {
    /// The file shard `shard` of this sweep writes.
    pub fn into_shard_file(self, shard: Shard) -> ShardFile {
        ShardFile {
            task: self.task,
            seeds: self.seeds,
            base_seed: self.base_seed,
            shard,
            digest: self.digest,
            wall_time_s: self.wall_time_s,
            controllers: self.controllers,
        }
    }

    /// Each controller's metrics in draw order, the draw indices dropped.
    pub fn results(self) -> Vec<(String, Vec<Option<Metrics>>)> {
        self.controllers
            .into_iter()
            .map(|c| (c.controller, c.draws.into_iter().map(|(_, m)| m).collect()))
            .collect()
    }
}

/// What a sweep's summary says, from every controller's runs in draw order.
pub struct Summary<'a> {
    pub task: &'a str,
    pub seeds: usize,
    pub base_seed: u64,
    pub results: &'a [(String, Vec<Option<Metrics>>)],
    pub wall_time_s: f64,
    /// The threads it ran on; `None` for merged shards (their wall times are summed).
    pub threads: Option<usize>,
}

impl Summary<'_> {
    /// The summary as JSON: `controllers`, `wins` and the header depend only on the draws'
    /// results, `timing` says how long it took.
    pub fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "task": self.task, "seeds": self.seeds, "base_seed": self.base_seed,
            "controllers": self.controllers(),
            "wins": sweep::wins(self.results),
            "timing": { "wall_time_s": self.wall_time_s, "threads": self.threads },
        })
    }

    /// The summary as text: what was drawn, the table, the wins matrices, the wall time.
    pub fn text(&self) -> String {
        let mut out = format!(
            "# sweep: {} ({} samples per controller: current seeds {}.., payload mass +-{:.0}%, b0 +-{:.0}%, plant model: vehicle mass +-{:.0}%, link masses and hull coefficients +-{:.0}%, a sensor suite's noise and rates x1/{s}..x{s})\n\n",
            self.task,
            self.seeds,
            self.base_seed,
            100.0 * sweep::PAYLOAD_MASS_SPREAD,
            100.0 * sweep::B0_SPREAD,
            100.0 * sweep::VEHICLE_MASS_SPREAD,
            100.0 * sweep::MODEL_COEFFICIENT_SPREAD,
            s = sweep::SENSOR_SPREAD,
        );
        out.push_str(&sweep::table(&self.controllers()));
        out.push('\n');
        for w in &sweep::wins(self.results) {
            out.push_str(&sweep::wins_table(w));
            out.push('\n');
        }
        let wall_s = self.wall_time_s;
        out.push_str(&match self.threads {
            Some(threads) => format!("wall time {wall_s:.1} s on {threads} threads\n"),
            None => format!("wall time {wall_s:.1} s, summed over the shards\n"),
        });
        out
    }

    fn controllers(&self) -> Vec<sweep::ControllerSweep> {
        self.results
            .iter()
            .map(|(name, runs)| sweep::summarise(name, runs))
            .collect()
    }
}
