//! The end of a run: how it ended ([`RunEnd`]), what it left behind ([`RunReport`]), its
//! final files, and `summary.json`, its counters next to its timing files.
//!
//! `summary.json` is written when the run starts and after every interval with `end: null`
//! (the run is in progress), and once more when it ends. Always under a temporary name and
//! renamed, so a process killed mid-write (SIGKILL) leaves the previous version whole.

use std::path::{Path, PathBuf};

use serde::Serialize;

use auvms_runtime::host::{self, CpuTimes, HostSteal};
use auvms_runtime::LoopMode;

use super::report::{self, Durability};
use super::{LoopGaps, Metric, RunCounters, RunTiming};

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum RunEnd {
    /// The plant flagged the last state of the run.
    Completed,
    /// No state for `plant_silent_ms`.
    PlantSilent,
    /// A state of another run arrived; that run starts next.
    NewRun,
    /// SIGTERM / SIGINT (or the caller's stop flag).
    Stopped,
}

/// What one run left behind.
#[derive(Debug, Clone, PartialEq)]
pub struct RunReport {
    pub run_id: u64,
    pub mode: LoopMode,
    pub end: RunEnd,
    pub counters: RunCounters,
    pub summary: report::TimingSummary,
    /// The folder of the timing files and `summary.json`, if they could be written.
    pub timing_dir: Option<PathBuf>,
    /// The first state refused in the run, as text.
    pub first_rejection: Option<String>,
    /// The host's steal time over the run (`None` where `/proc/stat` cannot be read).
    pub host_steal: Option<HostSteal>,
    /// The loop's periods by how late they were (realtime; empty in lockstep).
    pub loop_gaps: LoopGaps,
}

/// A run that has ended, before its files are written.
pub struct EndedRun {
    pub run_id: u64,
    pub mode: LoopMode,
    pub end: RunEnd,
    pub end_ns: u64,
    pub first_rejection: Option<String>,
    pub output_dir: PathBuf,
    /// The host's CPU counters when the run started.
    pub cpu_at_start: Option<CpuTimes>,
    pub period_ns: u64,
}

impl EndedRun {
    /// Waits for the run's writer thread (the last interval), writes the final timing files and
    /// `summary.json`, logs the run, and reports it. Runs on its own thread: nothing here is on
    /// the loop's path.
    pub fn write_files(self, timing: RunTiming) -> RunReport {
        let run_id = self.run_id;
        let host_steal = host::steal_since(self.cpu_at_start);
        let finished = timing.finish(self.end_ns);
        let loop_gaps = LoopGaps::of_histogram(
            &finished.totals[Metric::LoopPeriod as usize],
            self.period_ns,
        );
        let dir = finished
            .run_dir
            .clone()
            .unwrap_or_else(|| report::run_dir(&self.output_dir, run_id));
        let written = std::fs::create_dir_all(&dir).and_then(|()| {
            report::write_timing_files(
                &dir,
                run_id,
                self.mode.name(),
                &finished.totals,
                &finished.summary,
                Durability::PowerLoss,
            )
        });
        let timing_dir = match written {
            Ok(()) => Some(dir),
            Err(e) => {
                tracing::error!(
                    "run {run_id}: cannot write timing files in {}: {e}",
                    dir.display()
                );
                None
            }
        };
        if let Some(e) = &self.first_rejection {
            tracing::error!("run {run_id}: refused states from the plant, the first: {e}");
        }
        let run = RunReport {
            run_id,
            mode: self.mode,
            end: self.end,
            counters: finished.summary.counters,
            summary: finished.summary.clone(),
            timing_dir,
            first_rejection: self.first_rejection,
            host_steal,
            loop_gaps,
        };
        if let Some(dir) = &run.timing_dir {
            if let Err(e) = write(dir, &run) {
                tracing::error!(
                    "run {run_id}: cannot write {}/summary.json: {e}",
                    dir.display()
                );
            }
        }
        log_run(&run);
        run
    }
}

fn log_run(run: &RunReport) {
    let c = &run.counters;
    let h = |m: Metric| run.summary.histogram(m);
    let steal = run.host_steal.map_or("unknown".to_owned(), |s| {
        format!("{:.1} % ({:.2} CPU-s)", s.steal_percent, s.steal_s)
    });
    let join = |items: Vec<(String, u64)>| {
        items
            .iter()
            .filter(|(_, n)| *n > 0)
            .map(|(label, n)| format!("{label} {n}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    tracing::info!(
        "run {}: {} DEGRADED entries, {} DEGRADED ticks; stalls by length: [{}]; loop periods by lateness: [{}]; host steal {steal}",
        run.run_id,
        c.degraded_entries,
        c.degraded_ticks,
        join(c.stall_episodes.labelled().collect()),
        join(run.loop_gaps.labelled().collect()),
    );
    tracing::info!(
        "run {} ended ({:?}): {} ticks, {} missed deadlines, {} stale ticks, {} SAFE ticks, \
         {} refused states, {} SAFE entries, {} non-finite commands blocked, {} clamped; wake-up p99 {} ns, round trip p50 {} ns / p99 {} ns; files in {}",
        run.run_id,
        run.end,
        c.ticks,
        c.missed_deadlines,
        c.stale_ticks,
        c.safe_ticks,
        c.rejected_states,
        c.safe_entries,
        c.non_finite_commands,
        c.clamped_commands,
        h(Metric::WakeLatency).p99,
        h(Metric::RoundTrip).p50,
        h(Metric::RoundTrip).p99,
        run.timing_dir
            .as_ref()
            .map_or("(none)".to_owned(), |d| d.display().to_string()),
    );
}

#[derive(Serialize)]
struct SummaryFile<'a> {
    run_id: u64,
    mode: &'a str,
    /// `None` (`null`) while the run is in progress.
    end: Option<RunEnd>,
    #[serde(flatten)]
    counters: &'a RunCounters,
    /// The first state refused in the run, if any (known at the end).
    first_rejection: Option<&'a str>,
    /// The host's steal over the run, and the loop's periods by lateness (known at the end).
    #[serde(skip_serializing_if = "Option::is_none")]
    host_steal: Option<HostSteal>,
    #[serde(skip_serializing_if = "Option::is_none")]
    loop_gaps: Option<LoopGaps>,
}

impl SummaryFile<'_> {
    fn write(&self, dir: &Path, durability: Durability) -> std::io::Result<PathBuf> {
        let json = serde_json::to_string_pretty(self).map_err(std::io::Error::other)? + "\n";
        let path = dir.join("summary.json");
        report::write_atomically(&path, json.as_bytes(), durability)?;
        Ok(path)
    }
}

/// Writes `dir/summary.json` for the ended `run`, whole and synced; returns its path.
pub fn write(dir: &Path, run: &RunReport) -> std::io::Result<PathBuf> {
    SummaryFile {
        run_id: run.run_id,
        mode: run.mode.name(),
        end: Some(run.end),
        counters: &run.counters,
        first_rejection: run.first_rejection.as_deref(),
        host_steal: run.host_steal,
        loop_gaps: Some(run.loop_gaps),
    }
    .write(dir, Durability::PowerLoss)
}

/// Writes `dir/summary.json` of run `run_id` in progress (`end: null`), whole.
pub fn write_in_progress(
    dir: &Path,
    run_id: u64,
    mode: LoopMode,
    counters: &RunCounters,
) -> std::io::Result<()> {
    SummaryFile {
        run_id,
        mode: mode.name(),
        end: None,
        counters,
        first_rejection: None,
        host_steal: None,
        loop_gaps: None,
    }
    .write(dir, Durability::ProcessCrash)
    .map(|_| ())
}
