//! Everything written for one `auvms run` from its traces: metrics, `report.json`,
//! `report.md`, one telemetry CSV per controller, the task's figures and one latency plot per
//! run.

use std::path::Path;

use auvms_scenario::Scenario;

use crate::figures::{self, latency_figure, FigureSet};
use crate::metrics::{self, EndEffectorFn};
use crate::report::{ControllerReport, Report};
use crate::timing::{missed_deadlines, Mode, TimingHistograms};
use crate::trace::Trace;

/// The trace's states, commands and telemetry as one MCAP file, merged in publish-time order
/// (so its chunks do not overlap in time, which readers seek fastest).
fn write_mcap(trace: &Trace, path: &Path) -> Result<(), OutputError> {
    let mut log = crate::mcap::McapLog::create(path)?;
    let (mut s, mut c, mut t) = (0, 0, 0);
    let time = |h: &ipc_types::Header| h.publish_time_ns;
    loop {
        let next = [
            trace.states.get(s).map(|m| time(&m.header)),
            trace.commands.get(c).map(|m| time(&m.header)),
            trace.ticks.get(t).map(|m| time(&m.header)),
        ];
        let Some((which, _)) = next
            .iter()
            .enumerate()
            .filter_map(|(i, v)| v.map(|v| (i, v)))
            .min_by_key(|&(_, v)| v)
        else {
            break;
        };
        match which {
            0 => {
                log.state(&trace.states[s])?;
                s += 1;
            }
            1 => {
                log.command(&trace.commands[c])?;
                c += 1;
            }
            _ => {
                log.telemetry(&trace.ticks[t])?;
                t += 1;
            }
        }
    }
    Ok(log.finish()?)
}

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
    Mcap(#[from] crate::mcap::McapError),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        path: path.to_owned(),
        source,
    }
}

/// The report of a set of runs on one scenario (no files written).
pub fn build_report(
    scenario: &Scenario,
    mode: Mode,
    seed: u64,
    traces: &[Trace],
    end_effector: EndEffectorFn,
) -> Report {
    let controllers = traces
        .iter()
        .map(|trace| {
            let metrics = metrics::compute(
                trace,
                &scenario.actuator_limits,
                end_effector,
                &scenario.payload,
            );
            let timing = TimingHistograms::from_trace(trace).report(mode, missed_deadlines(trace));
            let simulated_s = trace
                .ticks
                .last()
                .map_or(0.0, |t| t.sim_time_ns as f64 * 1e-9);
            let real_time_factor = if trace.sim_wall_s > 0.0 {
                simulated_s / trace.sim_wall_s
            } else {
                0.0
            };
            (
                trace.controller.clone(),
                ControllerReport {
                    metrics,
                    sim_wall_s: trace.sim_wall_s,
                    real_time_factor,
                    timing,
                },
            )
        })
        .collect();
    Report {
        task: scenario.name.clone(),
        mode,
        seed,
        controllers,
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
    let report = build_report(scenario, mode, seed, traces, end_effector);
    for trace in traces {
        let stem = crate::selection::file_stem(&trace.controller);
        let path = dir.join(format!("telemetry_{stem}.csv"));
        crate::csv::write_file(trace, &path).map_err(io(&path))?;
        let path = dir.join(format!("telemetry_{stem}.mcap"));
        write_mcap(trace, &path)?;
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
