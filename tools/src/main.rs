//! `auvms`: run the paper's tasks end to end, tune the baselines, sweep, inspect the model.

use std::process::ExitCode;

mod allocate;
mod commands;
mod ctl;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "auvms",
    version,
    about = "Run, compare, tune and sweep the AUVMS controllers"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a task with one or more controllers over the real processes and report.
    Run(commands::RunArgs),
    /// Tune the laws' gains on in-process runs of Task I and Task II with the common cost.
    Tune(commands::TuneArgs),
    /// Monte Carlo over current seeds, payload mass, b0 error, the plant's model and (for a
    /// scenario with sensors) the sensor suite, in parallel.
    Sweep(commands::SweepArgs),
    /// Inspect the plant model.
    #[command(subcommand)]
    Model(ModelCommand),
    /// Latency and jitter against this machine's own limits, as ratios.
    Bench(commands::BenchArgs),
    /// A running controller: status, a live law switch, a live setting (exit status 2 on any
    /// error: unknown law or key, no controller on the prefix, no answer).
    Ctl(commands::CtlArgs),
    /// Record a live deployment's states, commands and telemetry to an MCAP file.
    Record(commands::RecordArgs),
    /// Allocate wrench demands (six numbers a line on stdin: X Y Z in N, K M N in N m) over a
    /// vehicle's thrusters: the thrusts, the attained wrench, whether it saturated (exit
    /// status 2 on a bad line, naming it).
    Allocate(allocate::AllocateArgs),
}

#[derive(Subcommand)]
enum ModelCommand {
    /// Print b0_i = (M^-1)_ii per channel at a scenario's initial configuration.
    B0(commands::B0Args),
}

fn main() -> ExitCode {
    auvms_runtime::logging::init("AUVMS_LOG", "warn");
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Run(args) => commands::run(args),
        Command::Tune(args) => commands::tune(args),
        Command::Sweep(args) => commands::sweep(args),
        Command::Model(ModelCommand::B0(args)) => commands::model_b0(args),
        Command::Ctl(args) => return ctl(args),
        Command::Bench(args) => commands::bench(args),
        Command::Record(args) => commands::record(args),
        Command::Allocate(args) => allocate::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("auvms: error: {}", one_line(&error));
            // Bad input (a refused config, model, gains or scenario file, an unknown name, a
            // refused command line) exits 2, as the daemon and the plant do.
            let bad_input = |e: &(dyn std::error::Error + 'static)| {
                e.downcast_ref::<auvms_config::ConfigError>().is_some()
                    || e.downcast_ref::<commands::BadInput>().is_some()
            };
            if error.chain().any(bad_input) {
                ExitCode::from(2)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}

/// `auvms ctl`: exit status 2 on every error, with the controller's answer as JSON on stdout
/// when it refused and `--json` was given.
fn ctl(args: &commands::CtlArgs) -> ExitCode {
    match ctl::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            if let (true, ctl::CtlError::Refused { json, .. }) = (args.json, &error) {
                println!("{json}");
            }
            eprintln!("auvms ctl: error: {error}");
            ExitCode::from(2)
        }
    }
}

/// The error and its causes on one line, leaving out a cause its parent already quotes.
fn one_line(error: &anyhow::Error) -> String {
    let mut line = error.to_string();
    for cause in error.chain().skip(1) {
        let text = cause.to_string();
        if !line.contains(&text) {
            line.push_str(": ");
            line.push_str(&text);
        }
    }
    line
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    /// Every option and argument of every subcommand says what it is for in `--help`.
    #[test]
    fn every_option_has_help_text() {
        fn walk(command: &clap::Command, path: &str, missing: &mut Vec<String>) {
            for arg in command.get_arguments() {
                let builtin = matches!(arg.get_id().as_str(), "help" | "version");
                if !builtin && !arg.is_hide_set() && arg.get_help().is_none() {
                    missing.push(format!("{path} {}", arg.get_id()));
                }
            }
            for sub in command.get_subcommands() {
                walk(sub, &format!("{path} {}", sub.get_name()), missing);
            }
        }
        let mut missing = Vec::new();
        walk(&Cli::command(), "auvms", &mut missing);
        assert!(missing.is_empty(), "options without help: {missing:?}");
    }
}
