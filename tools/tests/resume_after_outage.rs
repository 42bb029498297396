//! `auvms run --inject`: a plant that stalls for 10 ms while the vehicle moves. The controller
//! goes SAFE and, when states come back, picks up where it was: the run tracks as if nothing
//! happened. Real binaries, real iceoryx2, realtime mode.

use std::path::Path;
use std::process::Command;

use serde_json::Value;

/// Task I cut to 3 s, without its payload (attached from 5 s on).
fn short_task1(dir: &Path) -> std::path::PathBuf {
    let mut scenario = ipc_types::scenario::load_scenario("task1").unwrap();
    scenario.duration_s = 3.0;
    scenario.payload.clear();
    let path = dir.join("task1-3s.toml");
    std::fs::write(&path, toml::to_string(&scenario).unwrap()).unwrap();
    path
}

fn safe_entries(timing_root: &Path) -> u64 {
    let run = std::fs::read_dir(timing_root)
        .unwrap()
        .filter_map(Result::ok)
        .find(|e| e.file_name().to_string_lossy().starts_with("run-"))
        .expect("a run folder");
    let summary: Value =
        serde_json::from_slice(&std::fs::read(run.path().join("summary.json")).unwrap()).unwrap();
    summary["safe_entries"].as_u64().unwrap()
}

#[test]
fn a_10_ms_stall_of_the_plant_leaves_no_trace_in_the_tracking() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = short_task1(dir.path());
    let out = dir.path().join("run");
    let output = Command::new(env!("CARGO_BIN_EXE_auvms"))
        .arg("run")
        .arg(&scenario)
        .args([
            "--controller",
            "fsmadrc",
            "--inject",
            "freeze@2:0.01",
            "--json",
        ])
        .arg("--out")
        .arg(&out)
        .output()
        .expect("auvms starts");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let report: Value = serde_json::from_slice(&output.stdout).expect("stdout is JSON");
    // The stall happened and was seen: otherwise this test proves nothing.
    assert!(safe_entries(&out.join("timing").join("fsmadrc")) >= 1);
    let fsmadrc = &report["controllers"]["fsmadrc"];
    let max_pos_error_m = fsmadrc["max_pos_error_m"].as_f64().unwrap();
    let saturated = fsmadrc["saturated_fraction"].as_f64().unwrap();
    // Measured: 0.26 mm and no saturation (lockstep without a stall: 0.2 mm). A controller
    // re-initialised as at a run's start (rate 0, disturbance estimate from the zero force
    // of SAFE) instead reached 11 mm, its commands at the 1000 N limits for 1.6 % of the run.
    assert!(
        max_pos_error_m < 1e-3,
        "max position error {max_pos_error_m} m"
    );
    assert_eq!(saturated, 0.0, "commands saturated after the stall");
}
