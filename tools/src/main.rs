//! `auvms`: parses arguments and dispatches to the library.

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "auvms", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Latency and jitter against this machine's own limits, as ratios.
    Bench(auvms_tools::bench::BenchArgs),
}

fn main() -> anyhow::Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    match Cli::parse().command {
        Command::Bench(args) => auvms_tools::bench::run(&args)?,
    }
    Ok(())
}
