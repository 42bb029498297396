//! `auvms-bridge`: relays one deployment's state, command and telemetry between iceoryx2 on
//! this host and Zenoh, so that the plant and the controller can run on two hosts.
//!
//! ```text
//! plant's host:      auvms-bridge --side plant --prefix hil --listen tcp/0.0.0.0:7447
//! controller's host: auvms-bridge --side controller --prefix hil --connect tcp/rig.local:7447
//! ```
//!
//! Exit codes: 0 after SIGTERM / SIGINT, 2 for bad arguments or a failure (the message names
//! it).

use std::io::IsTerminal;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::Context;
use auvms_bridge::{BridgeConfig, Side};
use auvms_runtime::shutdown;
use clap::{Parser, ValueEnum};

#[derive(Parser)]
#[command(
    name = "auvms-bridge",
    version,
    about = "Relay an AUVMS deployment between iceoryx2 on this host and Zenoh (two-host HIL)"
)]
struct Cli {
    /// Which process runs on this host: `plant` (the bridge plays the controller toward it) or
    /// `controller` (the bridge plays the plant).
    #[arg(long)]
    side: SideArg,
    /// iceoryx2 service prefix of the deployment on this host.
    #[arg(long, default_value = ipc_types::service::DEFAULT_PREFIX)]
    prefix: String,
    /// Name of the deployment on the link, `auvms/<NAME>/state` and so on; both bridges must
    /// use the same one. Default: the prefix.
    #[arg(long, value_name = "NAME")]
    name: Option<String>,
    /// Zenoh endpoint to listen on, e.g. tcp/0.0.0.0:7447 (repeatable).
    #[arg(long, value_name = "ENDPOINT")]
    listen: Vec<String>,
    /// Zenoh endpoint to connect to, e.g. tcp/192.0.2.10:7447 (repeatable); retried while
    /// unreachable.
    #[arg(long, value_name = "ENDPOINT")]
    connect: Vec<String>,
    /// Seconds between two log lines of the counters (only when they changed).
    #[arg(long, default_value_t = 10.0, value_parser = positive_seconds)]
    stats_interval_s: f64,
}

#[derive(Clone, Copy, ValueEnum)]
enum SideArg {
    Plant,
    Controller,
}

fn positive_seconds(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(s) if s.is_finite() && s > 0.0 && s <= 86_400.0 => Ok(s),
        _ => Err(format!("{text:?}: expected seconds in (0, 86400]")),
    }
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
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_env("AUVMS_LOG")
                .unwrap_or_else(|_| "info,zenoh=warn,zenoh_transport=warn".into()),
        )
        .with_ansi(std::io::stderr().is_terminal())
        .with_writer(std::io::stderr)
        .init();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("auvms-bridge: {}", error_line(&e));
            ExitCode::from(2)
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    shutdown::install_handler().context("installing the SIGTERM handler")?;
    let config = BridgeConfig {
        side: match cli.side {
            SideArg::Plant => Side::Plant,
            SideArg::Controller => Side::Controller,
        },
        prefix: cli.prefix,
        name: cli.name,
        listen: cli.listen,
        connect: cli.connect,
        stats_interval: Duration::from_secs_f64(cli.stats_interval_s),
    };
    auvms_bridge::run(&config, shutdown::flag())?;
    Ok(())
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
