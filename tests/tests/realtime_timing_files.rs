//! A 5 s realtime run leaves its timing files, and the `.hlog` reads back to the counts of
//! `timing.json`.

use std::time::Duration;

use auvms_daemon::timing::Metric;
use auvms_tests::{
    binary, hlog_total_count, read_timing_json, unique_prefix, ChildGuard, ScratchDir,
};

const RUN_ID: &str = "5005";
const PERIODS_IN_5_S: u64 = 5_000;
/// The periods the controller accounts for may differ from the plant's by the run's edges
/// (the first tick answers the state in hand, the schedule re-aligns to the plant's phase).
const EDGE_PERIODS: u64 = 5;

#[test]
fn a_5_s_realtime_run_writes_hlog_hgrm_and_timing_json_with_matching_counts() {
    let _machine = auvms_tests::machine_alone();
    let prefix = unique_prefix("realtime-files");
    let dir = ScratchDir::new("realtime-files");
    let out = dir.path().join("timing");
    let mut controller = ChildGuard::spawn(
        &binary("auvms-controller"),
        &[
            "--prefix",
            &prefix,
            "--runs",
            "1",
            "--output-dir",
            out.to_str().unwrap(),
        ],
        &dir.path().join("controller.log"),
    );
    controller.wait_for_log("serving realtime", Duration::from_secs(10));
    let mut plant = ChildGuard::spawn(
        &binary("auvms-plant"),
        &[
            "serve",
            "--prefix",
            &prefix,
            "--duration-s",
            "5",
            "--run-id",
            RUN_ID,
        ],
        &dir.path().join("plant.log"),
    );
    assert!(
        plant.wait_exit(Duration::from_secs(30)).success(),
        "{}",
        plant.stderr()
    );
    assert!(
        controller.wait_exit(Duration::from_secs(10)).success(),
        "{}",
        controller.stderr()
    );

    let run_dir = out.join(format!("run-{RUN_ID}"));
    let timing = read_timing_json(&run_dir);
    assert_eq!(timing["mode"], "realtime");
    assert!(timing["missed_deadlines"].is_u64() && timing["stale_ticks"].is_u64());
    // Every period of the run is a tick served or a deadline skipped. The plant stretches its
    // 5,000 states over more periods when it misses ticks itself (a stalled host), so the
    // bound above is the plant's own count.
    let counter = |key: &str| {
        timing[key]
            .as_u64()
            .unwrap_or_else(|| panic!("{key} missing"))
    };
    let ticks = counter("ticks");
    let stale = counter("stale_ticks");
    let periods = ticks + counter("missed_deadlines");
    let plant_missed = missed_ticks_in_plant_log(&plant.stderr());
    assert!(
        periods + EDGE_PERIODS >= PERIODS_IN_5_S
            && periods <= PERIODS_IN_5_S + plant_missed + EDGE_PERIODS,
        "{ticks} ticks + {} missed deadlines against {PERIODS_IN_5_S} plant states and \
         {plant_missed} plant missed ticks",
        counter("missed_deadlines")
    );

    // Each histogram holds one value per tick it measures: wake latency every scheduled tick
    // (all but the first), the period between two of them, compute every answered tick, and
    // the state's age every answered tick after the first (whose age is the run's set-up).
    let answered = ticks - stale;
    let count_of = |metric: Metric| timing["histograms"][metric.name()]["count"].as_u64();
    assert_eq!(count_of(Metric::WakeLatency), Some(ticks - 1));
    assert_eq!(count_of(Metric::LoopPeriod), Some(ticks - 2));
    assert_eq!(count_of(Metric::Compute), Some(answered));
    assert_eq!(count_of(Metric::StateAge), Some(answered - 1));
    // The plant reports a round trip and a command age once it has heard a command.
    for metric in [Metric::RoundTrip, Metric::CommandAge] {
        let count = count_of(metric).unwrap();
        assert!(
            count > 0 && count <= answered,
            "{}: {count} values, {answered} answered ticks",
            metric.name()
        );
    }

    for metric in Metric::ALL {
        let name = metric.name();
        let summary = &timing["histograms"][name];
        let count = summary["count"].as_u64().unwrap();
        for key in ["min", "p50", "p90", "p99", "p999", "p9999", "max"] {
            assert!(summary[key].is_u64(), "{name}.{key} missing");
        }
        assert!(summary["p50"].as_u64() <= summary["p99"].as_u64());

        let hlog = run_dir.join(format!("{name}.hlog"));
        assert_eq!(
            hlog_total_count(&hlog),
            count,
            "{name}.hlog against timing.json"
        );

        let hgrm = std::fs::read_to_string(run_dir.join(format!("{name}.hgrm"))).unwrap();
        assert!(
            hgrm.contains(&format!("Total count    = {count:>12}")),
            "{name}.hgrm:\n{hgrm}"
        );
    }
}

/// The plant's "run N done: S states, M missed ticks, ..." line.
fn missed_ticks_in_plant_log(log: &str) -> u64 {
    let line = log
        .lines()
        .find(|line| line.contains(" missed ticks"))
        .unwrap_or_else(|| panic!("no run summary in the plant's log:\n{log}"));
    let before = &line[..line.find(" missed ticks").unwrap()];
    let number = before.rsplit(' ').next().unwrap_or_default();
    number
        .parse()
        .unwrap_or_else(|_| panic!("missed ticks in {line:?}"))
}
