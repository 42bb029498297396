//! A 5 s realtime run leaves its timing files, and the `.hlog` reads back to the counts of
//! `timing.json`.

use std::time::Duration;

use auvms_daemon::timing::Metric;
use auvms_tests::{
    binary, hlog_total_count, read_timing_json, unique_prefix, ChildGuard, ScratchDir,
};

const RUN_ID: &str = "5005";
const TICKS_IN_5_S: u64 = 5_000;
/// "About 5,000": a tick or two at the run's edges, and a few stale ticks on a loaded machine.
const COUNT_TOLERANCE: u64 = 100;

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
    for metric in Metric::ALL {
        let name = metric.name();
        let summary = &timing["histograms"][name];
        let count = summary["count"].as_u64().unwrap();
        assert!(
            count.abs_diff(TICKS_IN_5_S) <= COUNT_TOLERANCE,
            "{name}: {count} values, expected about {TICKS_IN_5_S}"
        );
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
