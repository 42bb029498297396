//! The comparison report of one `auvms run`: `report.json` (the schema of the project's docs),
//! `report.md`, and the table printed to the terminal.

use std::fmt::Write as _;
use std::path::Path;

use serde::ser::SerializeMap;
use serde::{Serialize, Serializer};

use crate::metrics::Metrics;
use crate::timing::{Mode, Percentiles, TimingReport};

/// One controller's block of the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControllerReport {
    #[serde(flatten)]
    pub metrics: Metrics,
    /// Wall time of the simulation alone (figures, files and process start-up excluded), s.
    pub sim_wall_s: f64,
    /// Simulated time over `sim_wall_s`: how many times faster than real time the run was.
    pub real_time_factor: f64,
    pub timing: TimingReport,
}

/// The whole report, controllers in the order they ran.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    pub task: String,
    pub mode: Mode,
    pub seed: u64,
    #[serde(serialize_with = "as_map")]
    pub controllers: Vec<(String, ControllerReport)>,
}

fn as_map<S: Serializer>(
    controllers: &[(String, ControllerReport)],
    serializer: S,
) -> Result<S::Ok, S::Error> {
    let mut map = serializer.serialize_map(Some(controllers.len()))?;
    for (name, report) in controllers {
        map.serialize_entry(name, report)?;
    }
    map.end()
}

fn us(p: Option<Percentiles>, pick: fn(&Percentiles) -> u64) -> String {
    p.map_or_else(|| "-".into(), |p| format!("{:.1}", pick(&p) as f64 / 1e3))
}

impl Report {
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("plain data serialises")
    }

    /// The comparison table in Markdown (also readable as plain text in a terminal).
    pub fn table(&self) -> String {
        let mut out = String::new();
        out.push_str(
            "| controller | rms pos (m) | max pos (m) | rms att (rad) | rms joint (rad) \
             | max joint (rad) | rms ee (m) | energy (J) | effort (N^2 s) | saturated (%) \
             | compute p99 (us) | round trip p99 (us) | wake p99 (us) | sim wall (s) |\n",
        );
        out.push_str("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
        for (name, r) in &self.controllers {
            let m = &r.metrics;
            let _ = writeln!(
                out,
                "| {name} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.1} | {:.3e} | {:.1} | {} | {} | {} | {:.3} ({:.0}x) |",
                m.rms_pos_error_m,
                m.max_pos_error_m,
                m.rms_att_error_rad,
                m.rms_joint_error_rad,
                m.max_joint_error_rad,
                m.rms_ee_error_m,
                m.energy_j,
                m.effort_n2s,
                100.0 * m.saturated_fraction,
                us(r.timing.compute_ns, |p| p.p99),
                us(r.timing.round_trip_ns, |p| p.p99),
                us(r.timing.wake_latency_ns, |p| p.p99),
                r.sim_wall_s,
                r.real_time_factor,
            );
        }
        out
    }

    /// One line naming the task, the mode and the seed.
    pub fn markdown_title(&self) -> String {
        format!(
            "# {} ({} mode, seed {})",
            self.task,
            self.mode.name(),
            self.seed
        )
    }

    /// `report.md`: the table, then the figures found in the output folder (`figures` are file
    /// names relative to it, PNG).
    pub fn markdown(&self, figures: &[(String, String)]) -> String {
        let mut out = format!("{}\n\n{}\n", self.markdown_title(), self.table());
        out.push_str(
            "Errors are rms / max over ticks of the Euclidean norm of the position, attitude, \
             joint and end-effector error vectors; energy is the integral of sum |u_i q_i'|, \
             effort the integral of |u|^2.\n\n",
        );
        for (title, file) in figures {
            let _ = writeln!(out, "## {title}\n\n![{title}]({file})\n");
        }
        out
    }

    /// Writes `report.json` and `report.md` into `dir`.
    pub fn write(&self, dir: &Path, figures: &[(String, String)]) -> std::io::Result<()> {
        std::fs::write(dir.join("report.json"), self.to_json() + "\n")?;
        std::fs::write(dir.join("report.md"), self.markdown(figures))
    }
}
