//! `auvms bench --secs 2 --json` end to end: the real binary, real iceoryx2, real timers.
//! Checks the shape of the results, never their values (this machine is shared and noisy).

use std::process::Command;

use serde_json::Value;

const SECS: &str = "2";

/// Figures every run has, whatever is installed.
const ALWAYS_MEASURED: [&str; 11] = [
    "timer",
    "daemon_wake",
    "round_trip",
    "ipc_busy_poll",
    "ipc_event",
    "compute_fsmadrc",
    "compute_smadrc",
    "compute_ladrc",
    "compute_pid",
    "compute_cflc",
    "compute_plant_step",
];
const FIGURE_FIELDS: [&str; 10] = [
    "id",
    "label",
    "kind",
    "under_load",
    "count",
    "p50",
    "p99",
    "p999",
    "max",
    "hgrm",
];
const RATIO_FIELDS: [&str; 4] = ["p50", "p99", "p999", "max"];

/// The speed step's figures (`auvms_bench::speed`) and the compute rows' targets.
const SPEED_FIGURES: [&str; 10] = [
    "compute_plant_step",
    "compute_fsmadrc",
    "inprocess_fsmadrc",
    "inprocess_smadrc",
    "inprocess_ladrc",
    "inprocess_pid",
    "inprocess_cflc",
    "inprocess_slowest",
    "lockstep_fsmadrc",
    "sweep",
];

fn run_bench(out: &std::path::Path) -> Value {
    let output = Command::new(env!("CARGO_BIN_EXE_auvms"))
        .args(["bench", "--secs", SECS, "--json", "--out"])
        .arg(out)
        .output()
        .expect("auvms starts");
    assert!(
        output.status.success(),
        "auvms bench failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).expect("stdout is JSON")
}

/// Every leaf is a finite number, a string or a bool; no nulls (serde_json writes NaN and
/// infinities as null).
fn assert_all_leaves_finite(value: &Value, path: &str) {
    match value {
        Value::Null => panic!("{path} is null (a non-finite number?)"),
        Value::Number(n) => {
            let x = n.as_f64().unwrap_or(f64::NAN);
            assert!(x.is_finite(), "{path} = {n} is not finite");
        }
        Value::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                assert_all_leaves_finite(item, &format!("{path}[{i}]"));
            }
        }
        Value::Object(fields) => {
            for (key, item) in fields {
                assert_all_leaves_finite(item, &format!("{path}.{key}"));
            }
        }
        Value::String(_) | Value::Bool(_) => {}
    }
}

#[test]
fn a_short_bench_reports_every_figure_with_finite_fields_and_writes_its_files() {
    let dir = tempfile::tempdir().unwrap();
    let report = run_bench(dir.path());

    assert_all_leaves_finite(&report, "bench.json");
    for key in [
        "date_utc", "kernel", "settings", "figures", "targets", "speed", "warnings",
    ] {
        assert!(report.get(key).is_some(), "bench.json has no {key}");
    }
    let figures = report["figures"].as_array().expect("figures is a list");
    let ids: Vec<&str> = figures.iter().filter_map(|f| f["id"].as_str()).collect();
    for id in ALWAYS_MEASURED {
        assert!(ids.contains(&id), "no figure {id} in {ids:?}");
    }
    for figure in figures {
        let id = figure["id"].as_str().unwrap();
        for field in FIGURE_FIELDS {
            assert!(figure.get(field).is_some(), "figure {id} has no {field}");
        }
        assert!(
            figure["count"].as_u64().unwrap() > 0,
            "figure {id} is empty"
        );
        assert!(
            figure["p50"].as_u64() <= figure["max"].as_u64(),
            "figure {id}"
        );
        if figure.get("baseline").is_some() {
            for field in RATIO_FIELDS {
                assert!(
                    figure["ratio"].get(field).is_some(),
                    "figure {id} has a baseline but no ratio.{field}"
                );
            }
        }
        let hgrm = dir.path().join(figure["hgrm"].as_str().unwrap());
        assert!(hgrm.exists(), "{} missing", hgrm.display());
    }

    // Step 6: every speed figure measured, positive, and those with a target judged on it.
    let speed = report["speed"].as_array().expect("speed is a list");
    let speed_ids: Vec<&str> = speed.iter().filter_map(|f| f["id"].as_str()).collect();
    for id in SPEED_FIGURES {
        assert!(
            speed_ids.contains(&id),
            "no speed figure {id} in {speed_ids:?}"
        );
    }
    for figure in speed {
        let id = figure["id"].as_str().unwrap();
        let value = figure["value"].as_f64().unwrap();
        assert!(value > 0.0, "speed {id} = {value}");
        if let Some(target) = figure.get("target") {
            let limit = target["limit"].as_f64().unwrap();
            let met = match target["bound"].as_str().unwrap() {
                "at_most" => value <= limit,
                "at_least" => value >= limit,
                bound => panic!("speed {id}: bound {bound}"),
            };
            assert_eq!(target["met"].as_bool(), Some(met), "speed {id}");
        }
    }

    let file: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("bench.json")).unwrap())
            .unwrap();
    assert_eq!(file, report, "bench.json and stdout differ");
    for plot in ["latency.png", "latency.svg"] {
        assert!(dir.path().join(plot).exists(), "{plot} missing");
    }
}
