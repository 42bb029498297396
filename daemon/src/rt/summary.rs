//! `summary.json` of a run: how it ended and its counters, next to its timing files.
//!
//! Written under a temporary name and renamed, so a process killed mid-write (SIGKILL) leaves
//! either the whole file or none.

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::control_loop::{RunEnd, RunReport};
use crate::timing::RunCounters;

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
