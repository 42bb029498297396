//! Every malformed or out-of-range config, for both binaries, ends in one error line that names
//! the file and the key (or the missing file), with exit code 2 and no panic.

use std::time::Duration;

use auvms_tests::{binary, unique_prefix, ChildGuard, ScratchDir};

const CONTROLLER: &str = "auvms-controller";
const PLANT: &str = "auvms-plant";

/// Binary, config file text, what the error line must name.
const MALFORMED: &[(&str, &str, &str)] = &[
    (CONTROLLER, "rate_hz = \n", "rate_hz"),
    (CONTROLLER, "rate_hx = 1000.0\n", "rate_hx"),
    (CONTROLLER, "rate_hz = \"fast\"\n", "rate_hz"),
    (CONTROLLER, "rate_hz = -1000.0\n", "rate_hz"),
    (CONTROLLER, "mode = \"fast\"\n", "mode"),
    (CONTROLLER, "service_prefix = \"\"\n", "service_prefix"),
    (
        CONTROLLER,
        "scenario = \"/nonexistent/scenario.toml\"\n",
        "/nonexistent/scenario.toml",
    ),
    (
        CONTROLLER,
        "[rt]\nfifo_priority = 120\n",
        "rt.fifo_priority",
    ),
    (
        CONTROLLER,
        "[rt]\ntimer_slack_ns = -1\n",
        "rt.timer_slack_ns",
    ),
    (
        CONTROLLER,
        "[rt]\nlock_memory = \"yes\"\n",
        "rt.lock_memory",
    ),
    (
        CONTROLLER,
        "[thresholds]\nstale_after_ticks = 0\n",
        "thresholds.stale_after_ticks",
    ),
    (
        CONTROLLER,
        "[thresholds]\nstale_after_ticks = -3\n",
        "stale_after_ticks",
    ),
    (
        CONTROLLER,
        "[thresholds]\nstate_wait_us = 5000\n",
        "thresholds.state_wait_us",
    ),
    (
        CONTROLLER,
        "[timing]\ninterval_s = 0.0\n",
        "timing.interval_s",
    ),
    (
        CONTROLLER,
        "[state_bounds]\nmax_abs_q = [1.0]\n",
        "max_abs_q",
    ),
    (
        CONTROLLER,
        "[state_bounds]\nmax_abs_qd = [0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\n",
        "state_bounds.max_abs_qd[0]",
    ),
    (
        CONTROLLER,
        "[controller]\nkind = \"lqr\"\n",
        "controller.kind",
    ),
    (
        CONTROLLER,
        "[controller]\nkind = \"fsmadrc\"\nsample_period_s = 0.002\n",
        "controller.sample_period_s",
    ),
    (
        CONTROLLER,
        "[controller]\nkind = \"pid\"\nb0 = [1.0, 1.0]\n",
        "controller.b0",
    ),
    (CONTROLLER, "[controler]\nkind = \"pid\"\n", "controler"),
    (PLANT, "hold_last_ms = -5.0\n", "hold_last_ms"),
    (PLANT, "lockstep_wait_ms = 0\n", "lockstep_wait_ms"),
    (PLANT, "duration_s = -1.0\n", "duration_s"),
    (
        PLANT,
        "scenario = \"/nonexistent/scenario.toml\"\n",
        "/nonexistent/scenario.toml",
    ),
    (
        PLANT,
        "model = \"/nonexistent/model.toml\"\n",
        "/nonexistent/model.toml",
    ),
    (PLANT, "[rt]\nfifo_priority = 100\n", "rt.fifo_priority"),
    (PLANT, "seedd = 3\n", "seedd"),
    (PLANT, "run_id = \"x\"\n", "run_id"),
    (PLANT, "mode = \"fast\"\n", "mode"),
    (PLANT, "start_delay_ms = [1]\n", "start_delay_ms"),
];

fn run_with_config(program: &str, text: &str, dir: &ScratchDir, case: usize) -> (i32, String) {
    let config = dir.path().join(format!("case-{case}.toml"));
    std::fs::write(&config, text).unwrap();
    let prefix = unique_prefix(&format!("bad-config-{case}"));
    let config = config.to_str().unwrap().to_owned();
    let mut args = vec!["--config", &config, "--prefix", &prefix];
    if program == PLANT {
        args.insert(0, "serve");
    }
    let log = dir.path().join(format!("case-{case}.log"));
    let mut child = ChildGuard::spawn(&binary(program), &args, &log);
    let status = child.wait_exit(Duration::from_secs(20));
    (status.code().unwrap_or(-1), child.stderr())
}

#[test]
fn every_malformed_config_gives_one_error_line_naming_file_and_key_and_exit_code_2() {
    let _machine = auvms_tests::machine_shared();
    let dir = ScratchDir::new("bad-config");
    let mut failures = Vec::new();
    for (case, &(program, text, key)) in MALFORMED.iter().enumerate() {
        let (code, stderr) = run_with_config(program, text, &dir, case);
        let file = format!("case-{case}.toml");
        let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
        let ok = code == 2
            && lines.len() == 1
            && (key.starts_with('/') || lines[0].contains(&file))
            && lines[0].contains(key)
            && !stderr.contains("panicked");
        if !ok {
            failures.push(format!("{program} {text:?} (code {code}):\n{stderr}"));
        }
    }
    assert!(MALFORMED.len() >= 20);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn a_missing_config_file_is_named_with_exit_code_2() {
    let _machine = auvms_tests::machine_shared();
    let dir = ScratchDir::new("missing-config");
    for program in [CONTROLLER, PLANT] {
        let mut args = vec!["--config", "/nonexistent/auvms.toml"];
        if program == PLANT {
            args.insert(0, "serve");
        }
        let mut child = ChildGuard::spawn(&binary(program), &args, &dir.path().join("log"));
        let status = child.wait_exit(Duration::from_secs(10));
        assert_eq!(status.code(), Some(2), "{program}");
        assert!(
            child.stderr().contains("/nonexistent/auvms.toml"),
            "{}",
            child.stderr()
        );
    }
}

/// A scenario whose `[sensors]` holds `line` instead of the shipped one.
fn scenario_with(dir: &ScratchDir, name: &str, key: &str, line: &str) -> String {
    let text = auvms_scenario::builtin::TASK2_SENSORS_TOML;
    let good = text
        .lines()
        .find(|l| l.starts_with(&format!("{key} = ")))
        .unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, text.replace(good, line)).unwrap();
    path.to_str().unwrap().to_owned()
}

#[test]
fn a_bad_sensor_value_in_the_scenario_exits_2_naming_file_key_value_and_range() {
    let _machine = auvms_tests::machine_shared();
    let dir = ScratchDir::new("bad-sensors");
    let cases = [
        (
            "noise_std",
            "noise_std = [0.05, 0.05, 0.005, 0.003, 0.003, 0.005, 0.0, 0.0, 20.0]",
            "sensors.noise_std[8]",
            "20",
        ),
        (
            "quantization",
            "quantization = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.835e-4, -1.0, 3.835e-4]",
            "sensors.quantization[7]",
            "-1",
        ),
        ("channel", "channel = 9", "sensors.dropouts[0].channel", "9"),
    ];
    let mut failures = Vec::new();
    for (case, (key, line, named, value)) in cases.iter().enumerate() {
        let file = format!("sensors-{case}.toml");
        let scenario = scenario_with(&dir, &file, key, line);
        for program in [CONTROLLER, PLANT] {
            let prefix = unique_prefix(&format!("bad-sensors-{case}"));
            let mut args = vec!["--scenario", &scenario, "--prefix", &prefix];
            if program == PLANT {
                args.insert(0, "serve");
            }
            let log = dir.path().join(format!("{program}-{case}.log"));
            let mut child = ChildGuard::spawn(&binary(program), &args, &log);
            let code = child.wait_exit(Duration::from_secs(20)).code();
            let stderr = child.stderr();
            let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
            let ok = code == Some(2)
                && lines.len() == 1
                && lines[0].contains(&file)
                && lines[0].contains(named)
                && lines[0].contains(&format!("= {value}"))
                && lines[0].contains("allowed");
            if !ok {
                failures.push(format!("{program} {line:?} (code {code:?}):\n{stderr}"));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
