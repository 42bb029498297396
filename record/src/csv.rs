//! The telemetry CSV of one run: one row per tick, SI units, and the controller's mode
//! (`NORMAL`, `DEGRADED`, `SAFE`) last.

use std::fmt::Write as _;
use std::io::{self, Write};
use std::path::Path;

use auvms_eval::trace::{Trace, CHANNEL_NAMES};

/// Column groups, each with one column per channel (`ref_x`, `q_x`, ...).
/// `q` and `qd` are what the controller was given (the sensors' output under a sensor suite);
/// `q_true` and `qd_true` are the plant's true state, on which every metric is computed.
pub const GROUPS: [&str; 13] = [
    "ref", "ref_vel", "q", "qd", "q_true", "qd_true", "u", "z1", "z2", "z3", "k", "w_o", "xi",
];

/// The header line.
pub fn header() -> String {
    let mut columns = vec!["t_s".to_string()];
    for group in GROUPS {
        columns.extend(CHANNEL_NAMES.iter().map(|c| format!("{group}_{c}")));
    }
    columns.extend(
        [
            "wake_latency_ns",
            "compute_ns",
            "round_trip_ns",
            "missed_deadlines",
            "mode",
        ]
        .map(String::from),
    );
    columns.join(",")
}

/// Writes the trace as CSV: the time with six decimals, every other value as Rust prints it
/// (the shortest text that reads back to the same `f64`), no quoting (no field needs it).
pub fn write(trace: &Trace, out: impl Write) -> io::Result<()> {
    let mut writer = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(out);
    writer.write_record(header().split(','))?;
    // One field's text, reused for every field.
    let mut field = String::new();
    for (i, tick) in trace.ticks.iter().enumerate() {
        let mut put = |value: &dyn std::fmt::Display| -> csv::Result<()> {
            field.clear();
            let _ = write!(field, "{value}");
            writer.write_field(&field)
        };
        put(&format_args!("{:.6}", trace.time_s(i)))?;
        for values in [
            &tick.reference_pos,
            &tick.reference_vel,
            &tick.q,
            &tick.qd,
            &tick.q_true,
            &tick.qd_true,
            &tick.u,
            &tick.z1,
            &tick.z2,
            &tick.z3,
            &tick.k,
            &tick.w_o,
            &tick.disturbance_true,
        ] {
            for v in values {
                put(v)?;
            }
        }
        let t = &tick.timing;
        put(&t.wake_latency_ns)?;
        put(&t.compute_ns)?;
        put(&t.round_trip_ns)?;
        put(&t.missed_deadlines)?;
        // The controller's fail-safe mode: NORMAL, DEGRADED or SAFE.
        put(&ipc_types::CommandMode::name_of(tick.mode))?;
        writer.write_record(None::<&[u8]>)?;
    }
    writer.flush()
}

/// Writes the trace to `path`.
pub fn write_file(trace: &Trace, path: &Path) -> io::Result<()> {
    write(trace, io::BufWriter::new(std::fs::File::create(path)?))
}
