//! The `auvms-controller` binary at its edges: `--print-config` prints the effective config,
//! gains included, as TOML that reads back, and a bad value or gains file is refused with exit
//! code 2 naming the key.
//!
//! Being an integration test of this package, it also makes `cargo test` build the binary that
//! the end-to-end tests in `tests/` start.

use std::process::Command;

const CONTROLLER: &str = env!("CARGO_BIN_EXE_auvms-controller");

/// What `auvms-controller --print-config ARGS` prints, as text and read back.
fn print_config(args: &[&str]) -> (String, auvms_daemon::config::DaemonConfig) {
    let output = Command::new(CONTROLLER)
        .arg("--print-config")
        .args(args)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let text = String::from_utf8(output.stdout).unwrap();
    let config = toml::from_str(&text).unwrap();
    (text, config)
}

#[test]
fn print_config_prints_toml_that_reads_back_as_the_daemon_config() {
    let (_, config) = print_config(&["--mode", "lockstep"]);
    assert_eq!(config.mode, auvms_runtime::LoopMode::Lockstep);
}

#[test]
fn a_bad_service_prefix_exits_2_naming_the_key() {
    let output = Command::new(CONTROLLER)
        .args(["--print-config", "--prefix", "bad prefix with spaces"])
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(2));
    let err = String::from_utf8_lossy(&output.stderr);
    assert!(err.contains("prefix"), "{err}");
}

#[test]
fn print_config_shows_the_gains_of_the_gains_file() {
    let paper = concat!(env!("CARGO_MANIFEST_DIR"), "/../gains/paper.toml");
    let (text, config) = print_config(&["--gains-file", paper]);
    assert!(text.starts_with("# law: fsmadrc; gains: "), "{text}");
    assert_eq!(config.controller.fsmadrc.c, [10.0; 9]);
    assert_eq!(config.controller.fsmadrc.w_o_max, [1200.0; 9]);
    assert!(config.gains_file.is_some());
}

#[test]
fn law_and_the_built_in_paper_gains_are_picked_on_the_command_line() {
    let paper = concat!(env!("CARGO_MANIFEST_DIR"), "/../gains/paper.toml");
    let (_, from_file) = print_config(&["--gains", paper]);
    let (text, by_name) = print_config(&["--law", "pid", "--gains", "paper"]);
    assert!(text.starts_with("# law: pid; gains: paper"), "{text}");
    assert_eq!(by_name.controller.kind.name(), "pid");
    assert_eq!(by_name.controller.fsmadrc, from_file.controller.fsmadrc);
    assert_eq!(by_name.controller.pid, from_file.controller.pid);
    let (_, tuned) = print_config(&["--gains", "tuned"]);
    assert_eq!(tuned.controller, print_config(&[]).1.controller);
}

#[test]
fn an_unknown_scenario_or_law_exits_2_naming_the_key_also_for_print_config() {
    for (args, needle) in [
        (["--scenario", "task9"], "key `scenario` = \"task9\""),
        (["--law", "pd"], "unknown law \"pd\""),
    ] {
        let output = Command::new(CONTROLLER)
            .arg("--print-config")
            .args(args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{err}");
        assert!(err.contains(needle), "{err}");
    }
}

#[test]
fn a_malformed_gains_file_exits_2_naming_the_file_and_the_key() {
    let path = std::env::temp_dir().join(format!("auvms-cli-gains-{}.toml", std::process::id()));
    std::fs::write(&path, "[pid]\nkp = [1.0, 1.0]\n").unwrap();
    let output = Command::new(CONTROLLER)
        .arg("--print-config")
        .arg("--gains-file")
        .arg(&path)
        .output()
        .unwrap();
    let _ = std::fs::remove_file(&path);
    assert_eq!(output.status.code(), Some(2));
    let err = String::from_utf8_lossy(&output.stderr);
    assert!(
        err.contains(&*path.to_string_lossy()) && err.contains("pid.kp"),
        "{err}"
    );
}
