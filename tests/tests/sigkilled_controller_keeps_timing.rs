//! Issue 15: a controller SIGKILLed 10 s into a realtime run leaves `.hlog` files holding at
//! least 9 s of intervals, which the hdrhistogram crate decodes (and, where it is installed,
//! the Python `hdrhistogram` package: required when `CI` is set, `.ci/run` installs it).

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use auvms_daemon::timing::Metric;
use auvms_tests::{binary, hlog_intervals, unique_prefix, ChildGuard, ScratchDir};

const RUN_ID: &str = "1515";
/// The plant would go on for a minute; the controller is killed long before.
const PLANT_RUN_S: &str = "60";
const KILLED_AFTER: Duration = Duration::from_secs(10);
/// With 1 s intervals, a kill loses at most the interval it lands in.
const MIN_RECOVERED: Duration = Duration::from_secs(9);
/// Wake-ups in 9 s at 1 kHz, less a fifth for deadlines a loaded machine misses.
const MIN_WAKE_UPS: u64 = 7_200;

#[test]
fn a_controller_sigkilled_10_s_into_a_run_leaves_9_s_of_decodable_intervals() {
    let _machine = auvms_tests::machine_alone();
    let prefix = unique_prefix("sigkill-files");
    let dir = ScratchDir::new("sigkill-files");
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
    let _plant = ChildGuard::spawn(
        &binary("auvms-plant"),
        &[
            "serve",
            "--prefix",
            &prefix,
            "--duration-s",
            PLANT_RUN_S,
            "--run-id",
            RUN_ID,
        ],
        &dir.path().join("plant.log"),
    );
    controller.wait_for_log(&format!("run {RUN_ID} started"), Duration::from_secs(30));
    std::thread::sleep(KILLED_AFTER);
    controller.kill_hard();

    let run_dir = out.join(format!("run-{RUN_ID}"));
    for metric in Metric::ALL {
        let path = run_dir.join(format!("{}.hlog", metric.name()));
        let intervals = hlog_intervals(&path);
        let covered: Duration = intervals.iter().map(|i| i.length).sum();
        eprintln!(
            "{}: {} intervals, {covered:?}, {} values",
            metric.name(),
            intervals.len(),
            intervals.iter().map(|i| i.count).sum::<u64>()
        );
        assert!(
            covered >= MIN_RECOVERED,
            "{}: {} intervals covering {covered:?}, expected at least {MIN_RECOVERED:?}",
            path.display(),
            intervals.len()
        );
        if metric == Metric::WakeLatency {
            let wake_ups: u64 = intervals.iter().map(|i| i.count).sum();
            assert!(
                wake_ups >= MIN_WAKE_UPS,
                "{}: {wake_ups} wake-ups",
                path.display()
            );
        }
        if let Some((count, covered_s)) = python_reading(&path) {
            assert_eq!(
                count,
                intervals.iter().map(|i| i.count).sum::<u64>(),
                "{}: the Python reader disagrees",
                path.display()
            );
            assert!(covered_s >= MIN_RECOVERED.as_secs_f64(), "{covered_s} s");
        }
    }

    // The summaries are whole (rewritten by rename) and say the run never ended.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run_dir.join("summary.json")).unwrap())
            .expect("summary.json is whole JSON");
    assert!(summary["end"].is_null(), "{summary}");
    let timing = auvms_tests::read_timing_json(&run_dir);
    assert!(
        timing["histograms"]["wake_latency_ns"]["count"]
            .as_u64()
            .is_some_and(|c| c >= MIN_WAKE_UPS),
        "{timing}"
    );
}

/// Total count and seconds covered of an `.hlog`, read by the Python `hdrhistogram` package;
/// `None` when it is not installed (outside CI).
fn python_reading(path: &Path) -> Option<(u64, f64)> {
    const SCRIPT: &str = r#"
import sys
from hdrh.histogram import HdrHistogram
from hdrh.log import HistogramLogReader
reader = HistogramLogReader(sys.argv[1], HdrHistogram(1, 10_000_000_000, 3))
count, covered_ms = 0, 0.0
while True:
    h = reader.get_next_interval_histogram()
    if h is None:
        break
    count += h.get_total_count()
    covered_ms += h.get_end_time_stamp() - h.get_start_time_stamp()
print(count, covered_ms / 1000.0)
"#;
    let probe = Command::new("python3")
        .args(["-c", "import hdrh.log"])
        .output();
    if !probe.is_ok_and(|o| o.status.success()) {
        assert!(
            std::env::var_os("CI").is_none(),
            "the Python hdrhistogram package is not installed in CI (.ci/run installs it)"
        );
        eprintln!("skipping the Python reader: `pip install hdrhistogram` to run it");
        return None;
    }
    let output = Command::new("python3")
        .args(["-c", SCRIPT])
        .arg(path)
        .output()
        .expect("python3 runs");
    assert!(
        output.status.success(),
        "the Python reader failed on {}: {}",
        path.display(),
        String::from_utf8_lossy(&output.stderr)
    );
    let text = String::from_utf8(output.stdout).expect("UTF-8");
    let mut fields = text.split_whitespace();
    let count = fields.next()?.parse().ok()?;
    let covered_s = fields.next()?.parse().ok()?;
    Some((count, covered_s))
}
