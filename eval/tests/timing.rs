//! The stalls of a trace: stale ticks, late publishes, degraded ticks.

use auvms_eval::timing::StallReport;
use auvms_eval::trace::Trace;
use ipc_types::CommandMode;

#[test]
fn stalls_of_a_trace_are_stretches_of_a_repeated_state_and_late_publishes() {
    // Ticks 1 ms apart answering states 0, 2 (one missed), 3, 3, 3 (two stale ticks), 6,
    // the last published 7 ms after the one before.
    let published_ms = [0, 1, 2, 3, 4, 11];
    let states = [0, 2, 3, 3, 3, 6];
    let ticks = published_ms
        .iter()
        .zip(states)
        .enumerate()
        .map(|(i, (&ms, state))| {
            let mut t = auvms_eval::trace::blank_telemetry();
            t.header.seq = i as u64;
            t.header.publish_time_ns = ms * 1_000_000;
            t.state_seq = state;
            t.sim_time_ns = state * 1_000_000;
            t.mode = if i == 4 {
                CommandMode::Degraded as u32
            } else {
                0
            };
            t
        })
        .collect();
    let report = StallReport::of_trace(&Trace::new("fsmadrc", ticks));
    assert_eq!(report.episodes["<=2ms"], 1);
    assert_eq!(report.episode_count(), 1);
    assert_eq!(report.degraded_ticks, 1);
    assert_eq!(report.loop_gaps["<1ms"], 4);
    assert_eq!(report.loop_gaps["5-10ms"], 1);
}
