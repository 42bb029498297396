//! `auvms-controller`: the 1 kHz controller daemon. Serves run after run of a plant over
//! iceoryx2 and writes each run's timing files; `--baseline` measures the bare timer loop.

use auvms_config::ConfigFile;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use auvms_control::config::ControllerKind;
use auvms_daemon::config::{DaemonConfig, ReferenceSource};
use auvms_daemon::rt::baseline;
use auvms_daemon::rt::control_loop::{self, ServeOptions};
use auvms_daemon::timing::{report, HistogramSummary};
use auvms_runtime::shutdown;
use auvms_runtime::LoopMode;
use clap::Parser;

/// Small blocks freed on the loop thread are reused there, so its steady state makes no heap
/// allocation (iceoryx2 0.10 boxes a sample state per loan; see `auvms_runtime::alloc`).
#[global_allocator]
static ALLOCATOR: auvms_runtime::alloc::RecyclingAllocator =
    auvms_runtime::alloc::RecyclingAllocator::system();

#[derive(Parser)]
#[command(
    name = "auvms-controller",
    version,
    about = "The AUVMS 1 kHz controller daemon",
    after_help = "Gains: every law's gains come from a gains set: `tuned` (gains/tuned.toml of \
                  the source tree, built into this binary, the default), `paper` (the \
                  paper's settings, gains/paper.toml, built in) or a gains file of that \
                  form; --gains (or the config key gains_file) picks it, and the config's \
                  [controller.*] keys apply on top. --print-config shows the law and the \
                  gains in use.\n\nExit status: 0 when served, 2 on bad input (command \
                  line, config, gains or scenario file) and when a plant of another \
                  scenario, mode or period is refused.\n\nEnvironment: RUST_LOG (tracing \
                  filter, default info)."
)]
struct Cli {
    /// Config file (TOML); keys left out keep the embedded defaults.
    #[arg(long)]
    config: Option<PathBuf>,
    /// The laws' gains: `tuned` (built in, gains/tuned.toml), `paper` (built in,
    /// gains/paper.toml) or a gains file in that form; overrides the config's `gains_file`.
    /// Default: `tuned`.
    #[arg(long, value_name = "paper|tuned|FILE", alias = "gains-file")]
    gains: Option<PathBuf>,
    /// Overrides `controller.kind`, the law that runs.
    #[arg(long, value_parser = law_name)]
    law: Option<ControllerKind>,
    /// Overrides `reference_source`: `shared_scenario` (the plant must announce this same
    /// scenario), `own_scenario` (track --scenario also for a plant that announces none) or
    /// `external` (track the reference published on <prefix>/controller/reference, e.g. by
    /// `auvms-ros2 --references`, within the config's [external_reference] bounds).
    #[arg(long, value_enum)]
    reference_source: Option<ReferenceSource>,
    /// Print the effective config (after --config, the gains file and the overrides below),
    /// gains included, and exit.
    #[arg(long)]
    print_config: bool,
    /// Fail instead of warning when a real-time set-up step is not possible.
    #[arg(long)]
    require_rt: bool,
    /// Overrides `mode` (realtime, lockstep).
    #[arg(long)]
    mode: Option<LoopMode>,
    /// Overrides `service_prefix`.
    #[arg(long)]
    prefix: Option<String>,
    /// Overrides `scenario` (task1, task2, task1_sensors, task2_sensors, family, holdout or a
    /// file); the plant must serve the same one.
    #[arg(long)]
    scenario: Option<String>,
    /// Overrides `output_dir`.
    #[arg(long)]
    output_dir: Option<PathBuf>,
    /// Exit after this many runs (default: serve until SIGTERM).
    #[arg(long)]
    runs: Option<u64>,
    /// Instead of serving, run the bare absolute-deadline timer loop for this many seconds
    /// under the same RT settings and write its wake-up latency to output_dir/baseline.
    #[arg(long, value_name = "SECONDS")]
    baseline: Option<f64>,
    /// Test hook: stop advancing the loop after this many ticks (the watchdog pings stop).
    #[arg(long, hide = true)]
    test_stall_after_ticks: Option<u64>,
}

/// A law by its config name, for `--law`.
fn law_name(name: &str) -> Result<ControllerKind, String> {
    ControllerKind::from_name(name).ok_or_else(|| {
        let names: Vec<_> = ControllerKind::ALL.iter().map(|k| k.name()).collect();
        format!("unknown law {name:?} (allowed: {})", names.join(", "))
    })
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("auvms-controller: {}", error_line(&e));
            ExitCode::from(2)
        }
    }
}

/// The error and its causes on one line, skipping a cause its parent already quotes.
fn error_line(error: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in error.chain() {
        let text = cause.to_string();
        if !line.contains(&text) {
            if !line.is_empty() {
                line.push_str(": ");
            }
            line.push_str(&text);
        }
    }
    line
}

fn run(cli: Cli) -> anyhow::Result<()> {
    // First, so that a SIGTERM during start-up (a slow mlockall) still ends in a clean exit.
    shutdown::install_handler().context("installing the SIGTERM handler")?;
    let mut config = DaemonConfig::load_with_gains(cli.config.as_deref(), cli.gains.as_deref())?;
    if let Some(law) = cli.law {
        config.controller.kind = law;
    }
    if let Some(source) = cli.reference_source {
        config.reference_source = source;
    }
    if let Some(mode) = cli.mode {
        config.mode = mode;
    }
    if let Some(prefix) = cli.prefix {
        config.service_prefix = prefix;
    }
    if let Some(scenario) = cli.scenario {
        config.scenario = scenario;
    }
    if let Some(dir) = cli.output_dir {
        config.output_dir = dir;
    }
    config
        .validate()
        .map_err(|e| e.in_file(std::path::Path::new("<command line>")))?;
    if cli.print_config {
        print!(
            "# law: {}; gains: {}, under the config's [controller.*] keys\n{}",
            config.controller.kind,
            config.gains_source(),
            config.to_toml()
        );
        return Ok(());
    }
    auvms_runtime::logging::init("RUST_LOG", "info");

    if let Some(seconds) = cli.baseline {
        return run_baseline(&config, cli.require_rt, seconds);
    }
    let options = ServeOptions {
        require_rt: cli.require_rt,
        max_runs: cli.runs,
        stall_after_ticks: cli.test_stall_after_ticks,
    };
    control_loop::serve(&config, &options, shutdown::flag(), &mut (), |_| {})?;
    Ok(())
}

fn run_baseline(config: &DaemonConfig, require_rt: bool, seconds: f64) -> anyhow::Result<()> {
    anyhow::ensure!(
        seconds.is_finite() && seconds > 0.0 && seconds <= 86_400.0,
        "--baseline {seconds}: allowed: (0, 86400] s"
    );
    let rt = auvms_runtime::rt_setup::apply_to_current_thread(&config.rt, require_rt)?;
    tracing::info!("real-time set-up: {}", rt.summary());
    let period_ns = config.period_ns();
    let ticks = (seconds * 1e9 / period_ns as f64).round() as u64;
    let (histogram, missed) = baseline::measure_wake_latency(ticks, period_ns, shutdown::flag());
    drop(rt);
    let dir = config.output_dir.join("baseline");
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    std::fs::write(
        dir.join("wake_latency_ns.hgrm"),
        report::percentile_distribution(&histogram),
    )?;
    let summary = HistogramSummary::of(&histogram);
    let json = serde_json::json!({
        "ticks": histogram.len(),
        "missed_deadlines": missed,
        "histograms": { "wake_latency_ns": summary },
    });
    std::fs::write(
        dir.join("timing.json"),
        serde_json::to_string_pretty(&json)? + "\n",
    )?;
    tracing::info!(
        "baseline: {} ticks, wake-up latency p50 {} ns, p99 {} ns, p99.9 {} ns, max {} ns, {} missed; files in {}",
        histogram.len(),
        summary.p50,
        summary.p99,
        summary.p999,
        summary.max,
        missed,
        dir.display()
    );
    Ok(())
}
