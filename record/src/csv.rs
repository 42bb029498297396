//! The telemetry CSV of one run: one row per tick, SI units, and the controller's mode
//! (`NORMAL`, `DEGRADED`, `SAFE`) last.

use std::fmt::Write as _;
use std::io::{self, Write};
use std::path::Path;

use auvms_eval::trace::{Trace, CHANNEL_NAMES};

/// Column groups, each with one column per channel (`ref_x`, `q_x`, ...).
/// `q` and `qd` are what the controller was given (the sensors' output under a sensor suite);
/// `q_true` and `qd_true` are the plant's true state, on which every metric is computed.
const GROUPS: [&str; 13] = [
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_row_holds_the_time_with_six_decimals_and_each_value_as_rust_prints_it() {
        let mut tick = auvms_eval::trace::blank_telemetry();
        tick.sim_time_ns = 1_234_567;
        tick.reference_pos[0] = 0.1;
        tick.q[8] = -1e-7;
        tick.u[3] = 1e21;
        tick.timing.wake_latency_ns = -5;
        tick.timing.missed_deadlines = 3;
        tick.mode = ipc_types::CommandMode::Degraded as u32;
        let mut out = Vec::new();
        write(&Trace::new("pid", vec![tick]), &mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        let row: Vec<&str> = text.lines().nth(1).unwrap().split(',').collect();
        let column = |name: &str| header().split(',').position(|c| c == name).unwrap();
        assert_eq!(row[0], "0.001235");
        assert_eq!(row[column("ref_x")], "0.1");
        assert_eq!(row[column("q_th3")], "-0.0000001");
        assert_eq!(row[column("u_phi")], "1000000000000000000000");
        assert_eq!(row[column("wake_latency_ns")], "-5");
        assert_eq!(row[column("missed_deadlines")], "3");
        assert_eq!(row[column("mode")], "DEGRADED");
        assert!(
            text.ends_with(",3,DEGRADED\n") && !text.contains('\r'),
            "{text:?}"
        );
    }

    #[test]
    fn every_row_has_as_many_fields_as_the_header() {
        let ticks = vec![auvms_eval::trace::blank_telemetry(); 3];
        let mut out = Vec::new();
        write(&Trace::new("pid", ticks), &mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        let widths: Vec<usize> = text.lines().map(|l| l.split(',').count()).collect();
        assert_eq!(widths.len(), 4);
        assert!(
            widths.iter().all(|&w| w == 1 + GROUPS.len() * 9 + 5),
            "{widths:?}"
        );
    }
}
