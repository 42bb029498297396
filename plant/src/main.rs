//! `auvms-plant`: the plant process. `simulate` runs the model open loop and writes a CSV;
//! `b0` prints the nominal input gains `b0_i = (M^-1)_ii` (and the paper's `1 / M_ii`); `serve` runs a scenario against the
//! controller daemon over iceoryx2.

use auvms_config::ConfigFile;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};
use plant_sim::simulate::{write_csv, OpenLoopRun};
use plant_sim::ModelParams;

/// Small blocks freed on the serving loop's thread are reused there, so its steady state makes
/// no heap allocation (iceoryx2 0.10 boxes a sample state per loan).
#[global_allocator]
static ALLOCATOR: auvms_runtime::alloc::RecyclingAllocator =
    auvms_runtime::alloc::RecyclingAllocator::system();

#[derive(Parser)]
#[command(name = "auvms-plant", version, about = "The coupled 9-DOF AUVMS plant")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Integrate the model open loop with constant generalized forces and write a CSV
    /// (`t,q0..q8,qd0..qd8`, one row per period).
    Simulate(SimulateArgs),
    /// Print the nominal input gain b0_i = (M^-1)_ii per channel at a configuration.
    B0(B0Args),
    /// Run a scenario over iceoryx2 against auvms-controller (realtime or lockstep), on the
    /// simulator or the loopback stub.
    Serve(ServeArgs),
}

#[derive(clap::Args)]
struct ServeArgs {
    /// Overrides `plant` (simulator, loopback).
    #[arg(long)]
    plant: Option<auvms_plant::config::PlantKind>,
    /// Config file (TOML); keys left out keep the embedded defaults.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Print the effective config (after --config and the overrides below) and exit.
    #[arg(long)]
    print_config: bool,
    /// Fail instead of warning when a real-time set-up step is not possible.
    #[arg(long)]
    require_rt: bool,
    /// Overrides `mode` (realtime, lockstep).
    #[arg(long)]
    mode: Option<auvms_runtime::LoopMode>,
    /// Overrides `service_prefix`.
    #[arg(long)]
    prefix: Option<String>,
    /// Overrides `scenario` (task1, task2, task1_sensors, task2_sensors or a file).
    #[arg(long)]
    scenario: Option<String>,
    /// Overrides `duration_s`.
    #[arg(long)]
    duration_s: Option<f64>,
    /// Overrides `run_id`.
    #[arg(long)]
    run_id: Option<u64>,
    /// Overrides `seed`.
    #[arg(long)]
    seed: Option<u64>,
    /// Inject a fault (tests, demos; repeatable): nan@T[:DURATION], freeze@T:DURATION, exit@T,
    /// T and DURATION in seconds of run time.
    #[arg(long = "inject", value_name = "FAULT")]
    inject: Vec<auvms_plant::inject::Fault>,
}

#[derive(clap::Args)]
struct SimulateArgs {
    /// Model file (TOML); the embedded default when omitted.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Simulated time, s.
    #[arg(long, default_value_t = 10.0, allow_hyphen_values = true)]
    duration: f64,
    /// Constant generalized forces, `i=VALUE` with channel i in 0..=8 (N, N m), comma-separated.
    #[arg(long, value_delimiter = ',', value_parser = parse_tau)]
    tau: Vec<(usize, f64)>,
    /// Current speed, m/s.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    current_speed: f64,
    /// Direction the current flows towards, degrees clockwise from north (x).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    current_heading: f64,
    /// Payload held at the end effector from t = 0, kg (density 2700 kg/m^3).
    #[arg(long, allow_hyphen_values = true)]
    payload_mass: Option<f64>,
    /// Initial configuration, nine comma-separated values (m, rad).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, num_args = 1)]
    q0: Option<Vec<f64>>,
    /// Output file; standard output when omitted.
    #[arg(long)]
    csv: Option<PathBuf>,
}

#[derive(clap::Args)]
struct B0Args {
    /// Model file (TOML); the embedded default when omitted.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Configuration, nine comma-separated values (m, rad); zero when omitted.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, num_args = 1)]
    q0: Option<Vec<f64>>,
}

fn parse_tau(s: &str) -> Result<(usize, f64), String> {
    let (i, v) = s
        .split_once('=')
        .ok_or_else(|| format!("`{s}`: expected i=VALUE"))?;
    let i: usize = i
        .trim()
        .parse()
        .map_err(|_| format!("`{s}`: channel must be an integer in 0..=8"))?;
    if i >= plant_sim::dynamics::DOF {
        return Err(format!("`{s}`: channel {i} is not in 0..=8"));
    }
    let v: f64 = v
        .trim()
        .parse()
        .map_err(|_| format!("`{s}`: value must be a number"))?;
    if !v.is_finite() {
        return Err(format!("`{s}`: value must be finite"));
    }
    Ok((i, v))
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            // --help, --version.
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            // clap's first line says what is wrong; the usage block after it is noise here.
            let text = e.to_string();
            let first = text.lines().next().unwrap_or("invalid arguments");
            eprintln!("auvms-plant: {}", first.trim_start_matches("error: "));
            return ExitCode::from(2);
        }
    };
    let result = match cli.command {
        Command::Simulate(args) => simulate(args),
        Command::B0(args) => b0(args),
        Command::Serve(args) => serve(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("auvms-plant: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn model(path: &Option<PathBuf>) -> anyhow::Result<ModelParams> {
    Ok(match path {
        Some(p) => plant_sim::load_model(p)?,
        None => plant_sim::default_model(),
    })
}

fn configuration(q0: &Option<Vec<f64>>) -> anyhow::Result<[f64; 9]> {
    match q0 {
        None => Ok([0.0; 9]),
        Some(v) => {
            let q: [f64; 9] = v.as_slice().try_into().map_err(|_| {
                anyhow::anyhow!("--q0: expected 9 comma-separated values, got {}", v.len())
            })?;
            if let Some(i) = q.iter().position(|x| !x.is_finite()) {
                anyhow::bail!("--q0: value {i} is not finite");
            }
            Ok(q)
        }
    }
}

fn simulate(args: SimulateArgs) -> anyhow::Result<()> {
    let model = model(&args.model)?;
    let mut tau = [0.0; 9];
    for (i, v) in &args.tau {
        tau[*i] = *v;
    }
    let run = OpenLoopRun {
        duration_s: args.duration,
        tau,
        current_speed_m_s: args.current_speed,
        current_heading_deg: args.current_heading,
        payload_mass_kg: args.payload_mass,
        q0: configuration(&args.q0)?,
    };
    // Before the output file is created.
    run.validate()?;
    match &args.csv {
        Some(path) => {
            let file = std::fs::File::create(path)
                .with_context(|| format!("cannot create {}", path.display()))?;
            let mut out = std::io::BufWriter::new(file);
            write_csv(&run, &model, &mut out)?;
            std::io::Write::flush(&mut out)
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        None => {
            let stdout = std::io::stdout();
            let mut out = std::io::BufWriter::new(stdout.lock());
            write_csv(&run, &model, &mut out)?;
        }
    }
    Ok(())
}

fn b0(args: B0Args) -> anyhow::Result<()> {
    let model = model(&args.model)?;
    let q = configuration(&args.q0)?;
    let b0 = plant_sim::nominal_b0(&model, &q);
    let m = plant_sim::AuvmsModel::new(&model).mass_matrix(&q, None);
    const NAMES: [&str; 9] = ["x", "y", "z", "phi", "theta", "psi", "th1", "th2", "th3"];
    for (i, (name, b)) in NAMES.iter().zip(b0).enumerate() {
        let paper = 1.0 / m[(i, i)];
        println!(
            "{i} {name:<5} b0 = {b:.6e}  (paper's 1/M_ii = {paper:.6e}, ratio {:.3})",
            b / paper
        );
    }
    Ok(())
}

fn serve(args: ServeArgs) -> anyhow::Result<()> {
    use auvms_plant::config::PlantConfig;

    // First, so that a SIGTERM during start-up still ends in a clean exit.
    auvms_runtime::shutdown::install_handler().context("installing the SIGTERM handler")?;
    let mut config = match &args.config {
        Some(path) => PlantConfig::load(path)?,
        None => PlantConfig::embedded()?,
    };
    if let Some(plant) = args.plant {
        config.plant = plant;
    }
    if let Some(mode) = args.mode {
        config.mode = mode;
    }
    if let Some(prefix) = args.prefix {
        config.service_prefix = prefix;
    }
    if let Some(scenario) = args.scenario {
        config.scenario = scenario;
    }
    if let Some(duration) = args.duration_s {
        config.duration_s = Some(duration);
    }
    if let Some(run_id) = args.run_id {
        config.run_id = run_id;
    }
    if let Some(seed) = args.seed {
        config.seed = Some(seed);
    }
    config
        .validate()
        .map_err(|e| e.in_file(std::path::Path::new("<command line>")))?;
    if args.print_config {
        print!("{}", config.to_toml());
        return Ok(());
    }
    auvms_runtime::logging::init("RUST_LOG", "info");
    let summary = auvms_plant::process::serve(
        &config,
        args.require_rt,
        &args.inject,
        auvms_runtime::shutdown::flag(),
    )?;
    auvms_plant::process::log_summary(&summary);
    Ok(())
}
