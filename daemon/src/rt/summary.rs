//! `summary.json` of a run: how it ended and its counters, next to its timing files.
//!
//! Written under a temporary name and renamed, so a process killed mid-write (SIGKILL) leaves
//! either the whole file or none.

use std::path::{Path, PathBuf};

use serde::Serialize;

use auvms_runtime::LoopMode;

use super::control_loop::{RunEnd, RunReport};
use crate::timing::{report, Metric, RunCounters, RunTiming};

/// A run that has ended, before its files are written.
pub struct EndedRun {
    pub run_id: u64,
    pub mode: LoopMode,
    pub end: RunEnd,
    pub end_ns: u64,
    pub first_rejection: Option<String>,
    pub output_dir: PathBuf,
}

impl EndedRun {
    /// Writes the timing files and `summary.json`, logs the run, and reports it. Runs on its
    /// own thread: nothing here is on the loop's path.
    pub fn write_files(self, timing: RunTiming) -> RunReport {
        let run_id = self.run_id;
        let finished = timing.finish(self.end_ns);
        let timing_dir =
            match report::write_run_files(&self.output_dir, run_id, self.mode.name(), &finished) {
                Ok(dir) => Some(dir),
                Err(e) => {
                    tracing::error!(
                        "run {run_id}: cannot write timing files in {}: {e}",
                        self.output_dir.display()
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
    end: RunEnd,
    #[serde(flatten)]
    counters: &'a RunCounters,
    /// The first state refused in the run, if any.
    first_rejection: Option<String>,
}

/// Writes `dir/summary.json` for `run` atomically; returns its path.
pub fn write(dir: &Path, run: &RunReport) -> std::io::Result<PathBuf> {
    let file = SummaryFile {
        run_id: run.run_id,
        mode: run.mode.name(),
        end: run.end,
        counters: &run.counters,
        first_rejection: run.first_rejection.clone(),
    };
    let json = serde_json::to_string_pretty(&file).map_err(std::io::Error::other)? + "\n";
    write_atomically(&dir.join("summary.json"), json.as_bytes())
}

/// `path` gets `bytes` whole or not at all: written to `path.tmp`, synced, renamed.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<PathBuf> {
    use std::io::Write as _;
    let tmp = path.with_extension("tmp");
    let mut out = std::fs::File::create(&tmp)?;
    out.write_all(bytes)?;
    out.sync_all()?;
    std::fs::rename(&tmp, path)?;
    Ok(path.to_owned())
}
