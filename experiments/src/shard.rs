//! Sweeps beyond one machine: `auvms sweep --shard I/N --out DIR` runs the draws `j` with
//! `j % N == I` and writes them, one metrics record per draw, to
//! `DIR/sweep-shard-I-of-N.json`; `auvms sweep merge DIR...` puts the shards back together in
//! draw order and summarises them with the same code as an unsharded sweep, so the table and
//! the JSON's results are the same, bit for bit (floats are written so that they read back
//! exactly). Only the timing (`wall_time_s`, `threads`) differs: the merge reports the sum of
//! the shards' wall times.
//!
//! A shard carries a digest of everything that decides its results (scenario, model, each
//! controller's config, the draws), so shards of different sweeps are refused at merge time.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use auvms_eval::metrics::Metrics;

/// Which slice of the draws a process runs: shard `index` of `count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// Whether draw `j` belongs to this shard.
    pub fn owns(&self, draw: usize) -> bool {
        draw % self.count == self.index
    }

    pub fn file_name(&self) -> String {
        format!("sweep-shard-{}-of-{}.json", self.index, self.count)
    }
}

impl std::str::FromStr for Shard {
    type Err = String;

    /// `I/N` with `0 <= I < N`, as Slurm's `$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT` give.
    fn from_str(text: &str) -> Result<Self, String> {
        let bad = || format!("--shard {text:?}: allowed: I/N with 0 <= I < N, e.g. 0/4");
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }
}

/// One controller's draws in a shard.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerDraws {
    pub controller: String,
    /// `(draw index, metrics)`; `None` for a run that diverged.
    pub draws: Vec<(usize, Option<Metrics>)>,
}

/// What one shard writes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShardFile {
    pub task: String,
    /// Draws of the whole sweep, per controller.
    pub seeds: usize,
    /// The scenario's seed: draw `j` runs seed `base_seed + j`.
    pub base_seed: u64,
    pub shard: Shard,
    /// FNV-1a of the scenario, model, configs and draws (see [`digest`]).
    pub digest: String,
    pub wall_time_s: f64,
    pub controllers: Vec<ControllerDraws>,
}

/// Why shards could not be written or merged.
#[derive(Debug, thiserror::Error)]
pub enum ShardError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: not a sweep shard (or not writable as one): {source}")]
    Parse {
        path: PathBuf,
        source: serde_json::Error,
    },
    #[error("no shard files (sweep-shard-I-of-N.json) in {0}")]
    NoShards(String),
    #[error("{path}: {what} differs from {first}'s; shards of different sweeps cannot be merged")]
    Mismatch {
        path: PathBuf,
        first: PathBuf,
        what: &'static str,
    },
    #[error("shard {index} of {count} is {problem}")]
    Coverage {
        index: usize,
        count: usize,
        problem: &'static str,
    },
    #[error("controller {controller}: draw {draw} is {problem}")]
    Draw {
        controller: String,
        draw: usize,
        problem: &'static str,
    },
}

/// A digest of `parts` (each already a canonical text: TOML of the scenario, model and
/// configs, the draws as JSON), for telling shards of different sweeps apart. FNV-1a, 64 bit:
/// not a defence against anyone, a guard against mixing up folders.
pub fn digest(parts: &[String]) -> String {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for part in parts {
        for byte in part.bytes().chain([0_u8]) {
            hash ^= u64::from(byte);
            hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    format!("{hash:016x}")
}

/// Writes `shard` into `dir` (created if missing); returns the file's path.
pub fn write(dir: &Path, shard: &ShardFile) -> Result<PathBuf, ShardError> {
    let io = |path: &Path| {
        let path = path.to_owned();
        move |source| ShardError::Io { path, source }
    };
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let path = dir.join(shard.shard.file_name());
    let text = serde_json::to_string_pretty(shard).map_err(|source| ShardError::Parse {
        path: path.clone(),
        source,
    })?;
    std::fs::write(&path, text + "\n").map_err(io(&path))?;
    Ok(path)
}

/// The shard files in `dirs` (each a folder of shards or a shard file).
fn shard_paths(dirs: &[PathBuf]) -> Result<Vec<PathBuf>, ShardError> {
    let mut paths = Vec::new();
    for dir in dirs {
        if dir.is_file() {
            paths.push(dir.clone());
            continue;
        }
        let entries = std::fs::read_dir(dir).map_err(|source| ShardError::Io {
            path: dir.clone(),
            source,
        })?;
        for entry in entries.flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            if name.starts_with("sweep-shard-") && name.ends_with(".json") {
                paths.push(entry.path());
            }
        }
    }
    paths.sort();
    if paths.is_empty() {
        let names: Vec<String> = dirs.iter().map(|d| d.display().to_string()).collect();
        return Err(ShardError::NoShards(names.join(", ")));
    }
    Ok(paths)
}

/// A merged sweep: per controller, every draw's metrics in draw order.
#[derive(Debug, Clone, PartialEq)]
pub struct Merged {
    pub task: String,
    pub seeds: usize,
    pub base_seed: u64,
    /// Sum of the shards' wall times, s.
    pub wall_time_s: f64,
    pub controllers: Vec<(String, Vec<Option<Metrics>>)>,
}

/// Reads the shards in `dirs` and checks that they are one sweep, every shard once, every draw
/// once.
pub fn merge(dirs: &[PathBuf]) -> Result<Merged, ShardError> {
    let shards = read_shards(&shard_paths(dirs)?)?;
    check_one_sweep(&shards)?;
    let (_, first) = &shards[0];
    let mut controllers = Vec::with_capacity(first.controllers.len());
    for (c, draws) in first.controllers.iter().enumerate() {
        let name = &draws.controller;
        controllers.push((name.clone(), draws_in_order(&shards, c, name)?));
    }
    Ok(Merged {
        task: first.task.clone(),
        seeds: first.seeds,
        base_seed: first.base_seed,
        wall_time_s: shards.iter().map(|(_, s)| s.wall_time_s).sum(),
        controllers,
    })
}

/// Every shard file at `paths`, parsed, with its path.
fn read_shards(paths: &[PathBuf]) -> Result<Vec<(PathBuf, ShardFile)>, ShardError> {
    let mut shards = Vec::with_capacity(paths.len());
    for path in paths {
        let text = std::fs::read_to_string(path).map_err(|source| ShardError::Io {
            path: path.clone(),
            source,
        })?;
        let shard: ShardFile = serde_json::from_str(&text).map_err(|source| ShardError::Parse {
            path: path.clone(),
            source,
        })?;
        shards.push((path.clone(), shard));
    }
    Ok(shards)
}

/// That `shards` (at least one) are of one sweep (the first one's) and hold each of its
/// shards exactly once.
fn check_one_sweep(shards: &[(PathBuf, ShardFile)]) -> Result<(), ShardError> {
    let (first_path, first) = &shards[0];
    let count = first.shard.count;
    let names = |shard: &ShardFile| -> Vec<String> {
        shard
            .controllers
            .iter()
            .map(|c| c.controller.clone())
            .collect()
    };
    let mut seen = vec![false; count];
    for (path, shard) in shards {
        let mismatch = |what| ShardError::Mismatch {
            path: path.clone(),
            first: first_path.clone(),
            what,
        };
        if shard.digest != first.digest || shard.task != first.task {
            return Err(mismatch("the scenario, model, configs or draws (digest)"));
        }
        if shard.seeds != first.seeds || shard.base_seed != first.base_seed {
            return Err(mismatch("the number of draws or the base seed"));
        }
        if shard.shard.count != count {
            return Err(mismatch("the shard count"));
        }
        if names(shard) != names(first) {
            return Err(mismatch("the controllers"));
        }
        let index = shard.shard.index;
        if index >= count || std::mem::replace(&mut seen[index], true) {
            return Err(ShardError::Coverage {
                index,
                count,
                problem: "given twice (or out of range)",
            });
        }
    }
    match seen.iter().position(|s| !s) {
        Some(index) => Err(ShardError::Coverage {
            index,
            count,
            problem: "missing",
        }),
        None => Ok(()),
    }
}

/// Controller `c`'s (`name`'s) metrics in draw order, from the shards that own each draw.
fn draws_in_order(
    shards: &[(PathBuf, ShardFile)],
    c: usize,
    name: &str,
) -> Result<Vec<Option<Metrics>>, ShardError> {
    let seeds = shards[0].1.seeds;
    let error = |draw: usize, problem: &'static str| ShardError::Draw {
        controller: name.to_string(),
        draw,
        problem,
    };
    let mut draws: Vec<Option<Option<Metrics>>> = vec![None; seeds];
    for (_, shard) in shards {
        for (draw, metrics) in &shard.controllers[c].draws {
            let problem = if *draw >= seeds {
                Some("beyond the sweep's draws")
            } else if !shard.shard.owns(*draw) {
                Some("in a shard that does not own it")
            } else if draws[*draw].is_some() {
                Some("given twice")
            } else {
                None
            };
            if let Some(problem) = problem {
                return Err(error(*draw, problem));
            }
            draws[*draw] = Some(metrics.clone());
        }
    }
    draws
        .into_iter()
        .enumerate()
        .map(|(draw, metrics)| metrics.ok_or_else(|| error(draw, "missing")))
        .collect()
}
