//! The telemetry CSV: its number formats and its row widths.

use auvms_eval::trace::Trace;
use auvms_record::csv::{header, write, GROUPS};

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
