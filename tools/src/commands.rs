//! The subcommands of `auvms`, as library functions over parsed arguments (`main.rs` only
//! parses and maps errors to one line and an exit code).

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context};
use auvms_config::ConfigFile;
use auvms_control::config::{ControllerKind, LawGains, BUILTIN_GAINS_NAME};
use auvms_scenario::{load_scenario, Scenario};
use plant_sim::ModelParams;
use rayon::prelude::*;

use crate::configs::{self, kind_of};
use crate::cost::tuning_cost;
use crate::kinematics::EndEffector;
use crate::metrics;
use crate::run::{self, inprocess, RunPlan};
use crate::selection::{ControllerChoice, GainSet};
use crate::sweep;
use crate::timing::Mode;

/// Writes `text` and a newline to stdout; a closed pipe (`auvms run --json | head`) ends the
/// output quietly instead of panicking.
fn print_out(text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match writeln!(out, "{text}").and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
        _ => Ok(()),
    }
}

/// A scenario by built-in name or path, with an error that says which names exist.
fn scenario(name: &str) -> anyhow::Result<Scenario> {
    if auvms_scenario::builtin::toml(name).is_none() && !std::path::Path::new(name).exists() {
        bail!(
            "scenario {name:?}: neither a built-in scenario ({}) nor an existing file",
            auvms_scenario::builtin::NAMES.join(", ")
        );
    }
    Ok(load_scenario(name)?)
}

/// The model every command uses: a file, or the embedded default.
fn model(path: &Option<PathBuf>) -> anyhow::Result<ModelParams> {
    Ok(match path {
        Some(p) => plant_sim::load_model(p)?,
        None => plant_sim::default_model(),
    })
}

fn kind(name: &str) -> anyhow::Result<ControllerKind> {
    kind_of(name).with_context(|| format!("unknown controller {name:?}"))
}

#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// `task1`, `task2`, `task1_sensors`, `task2_sensors` or a scenario file.
    #[arg(default_value = "task1")]
    pub scenario: String,
    /// Controllers to compare; `paper` is fsmadrc, pid and cflc.
    #[arg(long, value_enum, default_value = "paper")]
    pub controller: ControllerChoice,
    /// Gains of FSMADRC, SMADRC and LADRC: the shipped tuned set or the paper's untuned one
    /// (PID and CFLC have only tuned gains). `--controller all` reports both sets of the three
    /// laws whatever this says (rows `fsmadrc (paper)` and `fsmadrc`).
    #[arg(long, value_enum, default_value = "tuned")]
    pub gains: GainSet,
    #[arg(long, value_enum, default_value = "realtime")]
    pub mode: Mode,
    /// Seed of the current and the disturbance; the scenario's own when omitted.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Output folder; `runs/<UTC timestamp>` when omitted.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the report JSON to stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Plant model file; the embedded default when omitted.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// A fault the plant injects into every run (realtime and lockstep; repeatable):
    /// nan@T[:DURATION], freeze@T:DURATION, exit@T, seconds of run time.
    #[arg(long = "inject", value_name = "FAULT")]
    pub inject: Vec<auvms_plant::inject::Fault>,
}

/// `auvms run`.
pub fn run(args: &RunArgs) -> anyhow::Result<()> {
    let mut scenario = scenario(&args.scenario)?;
    if let Some(seed) = args.seed {
        scenario.seed = seed;
    }
    let model = model(&args.model)?;
    if args.mode == Mode::Inprocess && !args.inject.is_empty() {
        anyhow::bail!(
            "--inject needs the plant process: --mode realtime or lockstep, not inprocess"
        );
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(crate::clock::now_utc()));
    let plan = RunPlan {
        scenario,
        mode: args.mode,
        controllers: args.controller.entries(args.gains),
        out,
        show_progress: !args.json && std::io::stderr().is_terminal(),
    };
    let end_effector = EndEffector::new(&model);
    let fk = |q: &[f64; ipc_types::CHANNELS]| end_effector.position_ned_m(q);
    let report = match args.mode {
        Mode::Inprocess => {
            let mut source = inprocess::Source { model: &model };
            run::execute(&plan, &mut source, &fk)?
        }
        Mode::Realtime | Mode::Lockstep => {
            let mut source = run::ipc::Source::new(&model, plan.mode, &plan.out, &args.inject)?;
            run::execute(&plan, &mut source, &fk)?
        }
    };
    if args.json {
        print_out(&report.to_json())
    } else {
        print_out(&format!(
            "{}\n{}\n{}\noutputs in {}",
            report.markdown_title(),
            report.table(),
            report.phase_table(),
            plan.out.display()
        ))
    }
}

#[derive(Debug, clap::Args)]
pub struct TuneArgs {
    /// The law whose gains are tuned, or `all` for the five in turn (`paper` is fsmadrc, pid
    /// and cflc). With `--budget 0` the shipped gains' cost is only measured.
    #[arg(long, value_enum)]
    pub controller: ControllerChoice,
    /// Training scenarios (repeatable); the cost is the mean of their costs, each on its own
    /// seed. Task I and Task II unless given.
    #[arg(long = "task", default_values = ["task1", "task2"])]
    pub tasks: Vec<String>,
    /// Cost evaluations allowed per law (each evaluation runs every training scenario once).
    #[arg(long, default_value_t = 150)]
    pub budget: usize,
    /// Start from this gains file (the form of gains/tuned.toml) instead of the built-in gains.
    #[arg(long, value_name = "FILE")]
    pub gains_file: Option<PathBuf>,
    /// Write the gains as a gains file (a .toml file, e.g. gains/tuned.toml): the starting
    /// gains with every section tuned by this command in place, after each law.
    #[arg(long, value_name = "FILE")]
    pub write: Option<PathBuf>,
    #[arg(long)]
    pub model: Option<PathBuf>,
}

/// The training set of `auvms tune`: each scenario with the config `auvms run` gives it
/// (whose b0 and sample period each evaluation keeps).
struct Training {
    model: ModelParams,
    tasks: Vec<(Scenario, auvms_control::config::ControllerConfig)>,
}

impl Training {
    /// The mean over the training scenarios of the tuning cost of `gains` (its gains; b0 and
    /// the sample period are each scenario's). The scenarios run in parallel; the mean is
    /// summed in scenario order, so the cost is the same on any number of threads.
    fn cost(&self, gains: &auvms_control::config::ControllerConfig) -> f64 {
        let costs: Vec<f64> = self
            .tasks
            .par_iter()
            .map(|(scenario, run_config)| {
                let mut config = gains.clone();
                config.b0 = run_config.b0;
                config.sample_period_s = run_config.sample_period_s;
                match inprocess::run(&self.model, scenario, &config) {
                    Ok(trace) => {
                        tuning_cost(&trace, &scenario.actuator_limits, scenario.duration_s)
                    }
                    Err(_) => crate::cost::DIVERGED,
                }
            })
            .collect();
        costs.iter().sum::<f64>() / costs.len().max(1) as f64
    }
}

/// `auvms tune`.
pub fn tune(args: &TuneArgs) -> anyhow::Result<()> {
    if let Some(path) = &args.write {
        crate::tune::check_gains_path(path)?;
    }
    let model = model(&args.model)?;
    let mut tasks = Vec::new();
    for name in &args.tasks {
        let scenario = scenario(name)?;
        let run_config = configs::for_run(ControllerKind::default(), &model, &scenario)?;
        tasks.push((scenario, run_config));
    }
    let training = Training { model, tasks };
    let task_list = args.tasks.join(" + ");
    let (start, source, start_name) = match &args.gains_file {
        Some(path) => {
            let name = path.display().to_string();
            (
                LawGains::load(path)?,
                name.clone(),
                format!("the gains of {name}"),
            )
        }
        None => (
            LawGains::builtin().clone(),
            BUILTIN_GAINS_NAME.to_owned(),
            "the shipped gains".to_owned(),
        ),
    };
    let mut written = start.clone();
    let mut notes = vec![format!(
        "Gains found by auvms tune, starting from {source}."
    )];
    for name in args.controller.names() {
        let base =
            auvms_control::config::ControllerConfig::default_for(kind(name)?).with_gains(&start);
        let started = Instant::now();
        let start_cost = training.cost(&base);
        if args.budget == 0 {
            println!("# {name} on {task_list}: cost {start_cost:.5} with {start_name} (not tuned)");
            continue;
        }
        let (tuned, minimum) = crate::tune::tune(&base, args.budget, |c| training.cost(c));
        let note = format!(
            "auvms tune --controller {name} --budget {} on {task_list}: cost {start_cost:.5} -> {:.5} after {} runs",
            args.budget, minimum.cost, minimum.evaluations
        );
        println!(
            "# {note} ({:.1} s)\n{}",
            started.elapsed().as_secs_f64(),
            crate::tune::section_toml(&tuned)?
        );
        if let Some(path) = &args.write {
            written.set_section_of(&tuned);
            notes.push(note);
            crate::tune::write_gains(path, &written, &notes)?;
        }
    }
    Ok(())
}

#[derive(Debug, clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct SweepArgs {
    #[command(subcommand)]
    pub merge: Option<SweepCommand>,
    #[arg(long, default_value = "task1")]
    pub task: String,
    /// Monte Carlo samples per controller.
    #[arg(long, default_value_t = 50)]
    pub seeds: usize,
    #[arg(long, value_enum, default_value = "paper")]
    pub controller: ControllerChoice,
    /// Gains of FSMADRC, SMADRC and LADRC, as for `auvms run` (`all` sweeps both sets).
    #[arg(long, value_enum, default_value = "tuned")]
    pub gains: GainSet,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Run only shard I of N (the draws j with j % N == I) and write them to --out, for
    /// `auvms sweep merge` (batch schedulers: one shard per array task).
    #[arg(long, value_name = "I/N", requires = "out")]
    pub shard: Option<crate::shard::Shard>,
    /// Folder for the shard's file (`sweep-shard-I-of-N.json`).
    #[arg(long, requires = "shard")]
    pub out: Option<PathBuf>,
}

#[derive(Debug, clap::Subcommand)]
pub enum SweepCommand {
    /// Merge the shards of one sweep and print its table (or --json), as one unsharded run.
    Merge {
        /// Folders holding shard files, or shard files.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        #[arg(long)]
        json: bool,
    },
}

/// `auvms sweep`.
pub fn sweep(args: &SweepArgs) -> anyhow::Result<()> {
    if let Some(SweepCommand::Merge { dirs, json }) = &args.merge {
        let merged = crate::shard::merge(dirs)?;
        let threads = None;
        return print_sweep(
            &merged.task,
            merged.seeds,
            merged.base_seed,
            &merged.controllers,
            (merged.wall_time_s, threads),
            *json,
        );
    }
    if args.seeds == 0 {
        bail!("--seeds 0: allowed at least 1");
    }
    let scenario = scenario(&args.task)?;
    let model = model(&args.model)?;
    let samples = sweep::samples(args.seeds, scenario.seed);
    let owned: Vec<(usize, &sweep::Sample)> = samples
        .iter()
        .enumerate()
        .filter(|(j, _)| args.shard.is_none_or(|s| s.owns(*j)))
        .collect();
    let started = Instant::now();
    let mut digest_parts = vec![
        toml::to_string(&scenario)?,
        toml::to_string(&model)?,
        serde_json::to_string(&samples)?,
    ];
    let mut per_controller = Vec::new();
    for entry in args.controller.entries(args.gains) {
        // The controller's config, b0 included, comes from the nominal model.
        let config = configs::for_entry(&entry, &model, &scenario)?;
        digest_parts.push(toml::to_string(&config)?);
        let results = sweep::run_draws(&model, &scenario, &config, &owned);
        per_controller.push((entry.label(), results));
    }
    let wall_s = started.elapsed().as_secs_f64();
    if let (Some(shard), Some(out)) = (args.shard, &args.out) {
        let file = crate::shard::ShardFile {
            task: scenario.name.clone(),
            seeds: args.seeds,
            base_seed: scenario.seed,
            shard,
            digest: crate::shard::digest(&digest_parts),
            wall_time_s: wall_s,
            controllers: per_controller
                .into_iter()
                .map(|(name, draws)| crate::shard::ControllerDraws {
                    controller: name,
                    draws,
                })
                .collect(),
        };
        let path = crate::shard::write(out, &file)?;
        eprintln!(
            "shard {}/{}: {} draws per controller in {wall_s:.1} s, written to {}",
            shard.index,
            shard.count,
            owned.len(),
            path.display()
        );
        return Ok(());
    }
    let results: Vec<(String, Vec<Option<metrics::Metrics>>)> = per_controller
        .into_iter()
        .map(|(name, draws)| (name, draws.into_iter().map(|(_, m)| m).collect()))
        .collect();
    print_sweep(
        &scenario.name,
        args.seeds,
        scenario.seed,
        &results,
        (wall_s, Some(rayon::current_num_threads())),
        args.json,
    )
}

/// Prints a sweep's summary from every controller's runs in draw order: the table and the
/// wins matrices, or JSON whose `controllers`, `wins` and header depend only on the draws'
/// results (the same for a sharded and an unsharded sweep) and whose `timing` says how long
/// it took.
fn print_sweep(
    task: &str,
    seeds: usize,
    base_seed: u64,
    results: &[(String, Vec<Option<metrics::Metrics>>)],
    (wall_s, threads): (f64, Option<usize>),
    json: bool,
) -> anyhow::Result<()> {
    let summaries: Vec<_> = results
        .iter()
        .map(|(name, runs)| sweep::summarise(name, runs))
        .collect();
    let wins = sweep::wins(results);
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "task": task, "seeds": seeds, "base_seed": base_seed,
                "controllers": summaries,
                "wins": wins,
                "timing": { "wall_time_s": wall_s, "threads": threads },
            }))?
        );
    } else {
        println!(
            "# sweep: {task} ({seeds} samples per controller: current seeds {base_seed}.., payload mass +-{:.0}%, b0 +-{:.0}%, plant model: vehicle mass +-{:.0}%, link masses and hull coefficients +-{:.0}%, a sensor suite's noise and rates x1/{s}..x{s})\n",
            100.0 * sweep::PAYLOAD_MASS_SPREAD,
            100.0 * sweep::B0_SPREAD,
            100.0 * sweep::VEHICLE_MASS_SPREAD,
            100.0 * sweep::MODEL_COEFFICIENT_SPREAD,
            s = sweep::SENSOR_SPREAD,
        );
        println!("{}", sweep::table(&summaries));
        for w in &wins {
            println!("{}", sweep::wins_table(w));
        }
        match threads {
            Some(threads) => println!("wall time {wall_s:.1} s on {threads} threads"),
            None => println!("wall time {wall_s:.1} s, summed over the shards"),
        }
    }
    Ok(())
}

#[derive(Debug, clap::Args)]
pub struct B0Args {
    /// Scenario whose initial configuration is used.
    #[arg(long, default_value = "task1")]
    pub task: String,
    #[arg(long)]
    pub model: Option<PathBuf>,
}

/// `auvms model b0`.
pub fn model_b0(args: &B0Args) -> anyhow::Result<()> {
    let scenario = scenario(&args.task)?;
    let b0 = plant_sim::nominal_b0(&model(&args.model)?, &scenario.initial.q);
    println!(
        "# b0_i = (M^-1)_ii at the initial configuration of {}",
        scenario.name
    );
    println!("# (1/kg for x, y, z; 1/(kg m^2) for the angles and joints)");
    for (name, b) in crate::trace::CHANNEL_NAMES.iter().zip(b0) {
        println!("{name:>6} {b:.6e}");
    }
    println!("b0 = [{}]", b0.map(|b| format!("{b:.6e}")).join(", "));
    Ok(())
}
