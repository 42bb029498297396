//! The daemon keeps running after a run and serves the next plant without a restart.

use std::time::Duration;

use auvms_tests::{binary, read_timing_json, unique_prefix, ChildGuard, ScratchDir};

const RUN_DURATION_S: &str = "2";
const TICKS_PER_RUN: u64 = 2_001;

#[test]
fn a_second_run_against_the_same_daemon_works_without_restarting_it() {
    let _machine = auvms_tests::machine_shared();
    let prefix = unique_prefix("second-run");
    let dir = ScratchDir::new("second-run");
    let out = dir.path().join("timing");
    let mut controller = ChildGuard::spawn(
        &binary("auvms-controller"),
        &[
            "--mode",
            "lockstep",
            "--prefix",
            &prefix,
            "--runs",
            "2",
            "--output-dir",
            out.to_str().unwrap(),
        ],
        &dir.path().join("controller.log"),
    );
    controller.wait_for_log("serving lockstep", Duration::from_secs(10));
    for run_id in ["101", "102"] {
        let mut plant = ChildGuard::spawn(
            &binary("auvms-plant"),
            &[
                "serve",
                "--mode",
                "lockstep",
                "--prefix",
                &prefix,
                "--duration-s",
                RUN_DURATION_S,
                "--run-id",
                run_id,
            ],
            &dir.path().join(format!("plant-{run_id}.log")),
        );
        assert!(
            plant.wait_exit(Duration::from_secs(30)).success(),
            "{}",
            plant.stderr()
        );
        controller.wait_for_log(
            &format!("run {run_id} ended (Completed)"),
            Duration::from_secs(10),
        );
    }
    assert!(
        controller.wait_exit(Duration::from_secs(10)).success(),
        "{}",
        controller.stderr()
    );
    // Log files hold plain text: colour codes only go to a terminal.
    for log in ["controller.log", "plant-101.log", "plant-102.log"] {
        let text = std::fs::read_to_string(dir.path().join(log)).unwrap();
        assert!(!text.is_empty(), "{log} is empty");
        assert!(
            !text.contains('\u{1b}'),
            "{log} holds ANSI escape codes:\n{text}"
        );
    }
    for run_id in ["101", "102"] {
        let timing = read_timing_json(&out.join(format!("run-{run_id}")));
        assert_eq!(
            timing["ticks"].as_u64(),
            Some(TICKS_PER_RUN),
            "run {run_id}"
        );
        assert_eq!(timing["stale_ticks"].as_u64(), Some(0), "run {run_id}");
    }
}
