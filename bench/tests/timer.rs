//! The timer baseline wakes once per period.

use std::time::Duration;

use auvms_bench::timer::{run, PERIOD_NS};
use auvms_runtime::rt_setup::RtConfig;

const SHORT_RUN: Duration = Duration::from_millis(50);

#[test]
fn a_timer_run_records_one_wake_up_per_period() {
    let normal = RtConfig {
        fifo_priority: 0,
        ..RtConfig::default()
    };
    let run = run(normal, SHORT_RUN).unwrap();
    let expected = SHORT_RUN.as_nanos() as u64 / PERIOD_NS;
    assert_eq!(run.wake_latency.len(), expected);
}
