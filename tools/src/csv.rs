//! The telemetry CSV of one run: one row per tick, SI units.

use std::io::{self, Write};
use std::path::Path;

use crate::trace::{Trace, CHANNEL_NAMES};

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
        ]
        .map(String::from),
    );
    columns.join(",")
}

/// Writes the trace as CSV.
pub fn write(trace: &Trace, out: &mut impl Write) -> io::Result<()> {
    writeln!(out, "{}", header())?;
    for (i, tick) in trace.ticks.iter().enumerate() {
        write!(out, "{:.6}", trace.time_s(i))?;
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
                write!(out, ",{v}")?;
            }
        }
        let t = &tick.timing;
        writeln!(
            out,
            ",{},{},{},{}",
            t.wake_latency_ns, t.compute_ns, t.round_trip_ns, t.missed_deadlines
        )?;
    }
    Ok(())
}

/// Writes the trace to `path`.
pub fn write_file(trace: &Trace, path: &Path) -> io::Result<()> {
    let mut file = io::BufWriter::new(std::fs::File::create(path)?);
    write(trace, &mut file)?;
    file.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_row_has_as_many_fields_as_the_header() {
        let ticks = vec![crate::trace::blank_telemetry(); 3];
        let mut out = Vec::new();
        write(&Trace::new("pid", ticks), &mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        let widths: Vec<usize> = text.lines().map(|l| l.split(',').count()).collect();
        assert_eq!(widths.len(), 4);
        assert!(
            widths.iter().all(|&w| w == 1 + GROUPS.len() * 9 + 4),
            "{widths:?}"
        );
    }
}
