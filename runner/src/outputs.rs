//! Everything written for one `auvms run` from its traces: `report.json`, `report.md`, one
//! telemetry CSV and one MCAP file per controller, the task's figures and one latency plot per
//! run.

use std::path::Path;

use auvms_eval::metrics::EndEffectorFn;
use auvms_eval::report::Report;
use auvms_eval::selection::file_stem;
use auvms_eval::timing::{Mode, TimingHistograms};
use auvms_eval::trace::Trace;
use auvms_figures::{self as figures, latency_figure, FigureSet};
use auvms_record::mcap::{self, McapError};
use auvms_scenario::Scenario;

/// Why the outputs could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("{path}: {source}")]
    Io {
        path: std::path::PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Figure(#[from] figures::FigureError),
    #[error(transparent)]
    Mcap(#[from] McapError),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        path: path.to_owned(),
        source,
    }
}

/// Writes every output file into `dir` (created if missing) and returns the report.
pub fn write_all(
    dir: &Path,
    scenario: &Scenario,
    mode: Mode,
    seed: u64,
    traces: &[Trace],
    end_effector: EndEffectorFn,
) -> Result<Report, OutputError> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let report = Report::of_runs(scenario, mode, seed, traces, end_effector);
    for trace in traces {
        let stem = file_stem(&trace.controller);
        let path = dir.join(format!("telemetry_{stem}.csv"));
        auvms_record::csv::write_file(trace, &path).map_err(io(&path))?;
        let path = dir.join(format!("telemetry_{stem}.mcap"));
        mcap::write_trace(trace, &path)?;
    }
    let set = FigureSet {
        task: &scenario.name,
        traces,
        limits: &scenario.actuator_limits,
        end_effector,
    };
    let mut written = if is_hover_task(scenario) {
        figures::task2_figures(&set, dir)?
    } else {
        figures::task1_figures(&set, dir)?
    };
    for trace in traces {
        let figure = latency_figure(
            &trace.controller,
            mode.name(),
            &TimingHistograms::from_trace(trace),
            mode == Mode::Realtime,
        );
        figures::render(&figure, dir)?;
        written.push((figure.title, format!("{}.png", figure.file_stem)));
    }
    report.write(dir, &written).map_err(io(dir))?;
    Ok(report)
}

/// Task II-like scenarios (the vehicle holds still, only the joints move) get the paper's
/// Task II figures; every other scenario gets the Task I set.
pub fn is_hover_task(scenario: &Scenario) -> bool {
    use auvms_scenario::ChannelTrajectory;
    scenario.reference[..6]
        .iter()
        .all(|r| matches!(r, ChannelTrajectory::Constant { .. }))
}
