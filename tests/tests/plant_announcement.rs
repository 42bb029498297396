//! A controller refuses a plant set up for another scenario, mode or period, with exit status
//! 2 and an error naming both sides' values, within a second of the run's first state; a plant
//! that announces no scenario (hardware) is served only when the controller's reference source
//! is its own scenario. The real binaries over real iceoryx2, each test on its own prefix.

use std::process::Command;
use std::time::{Duration, Instant};

use auvms_ipc::PlantPorts;
use auvms_tests::{binary, unique_prefix, ChildGuard, ScratchDir};
use ipc_types::{PlantAnnouncement, PlantState, ServiceNames};

/// How long after the run's first state the controller must have exited.
const REFUSED_WITHIN: Duration = Duration::from_secs(1);

fn start_controller(prefix: &str, dir: &ScratchDir, extra: &[&str]) -> ChildGuard {
    let timing = dir.path().join("timing").display().to_string();
    let mut args = vec!["--prefix", prefix, "--runs", "1", "--output-dir", &timing];
    args.extend_from_slice(extra);
    let mut controller = ChildGuard::spawn(
        &binary("auvms-controller"),
        &args,
        &dir.path().join("controller.log"),
    );
    controller.wait_for_log("serving ", Duration::from_secs(10));
    controller
}

fn start_plant(prefix: &str, dir: &ScratchDir, extra: &[&str]) -> ChildGuard {
    let mut args = vec!["serve", "--prefix", prefix, "--duration-s", "3"];
    args.extend_from_slice(extra);
    ChildGuard::spawn(&binary("auvms-plant"), &args, &dir.path().join("plant.log"))
}

/// The controller exits 2 within [`REFUSED_WITHIN`] of the plant's first state (the plant's
/// "run N:" line is logged just before it), naming every one of `needles`.
fn assert_refused(controller: &mut ChildGuard, plant: &mut ChildGuard, needles: &[&str]) {
    plant.wait_for_log("run ", Duration::from_secs(10));
    let first_state = Instant::now();
    let status = controller.wait_exit(Duration::from_secs(10));
    let elapsed = first_state.elapsed();
    let log = controller.stderr();
    assert_eq!(status.code(), Some(2), "{log}");
    assert!(
        elapsed < REFUSED_WITHIN,
        "exited {elapsed:?} after the first state: {log}"
    );
    for needle in needles {
        assert!(log.contains(needle), "{needle:?} not in: {log}");
    }
    assert!(!log.contains(" started: "), "a run was served: {log}");
}

#[test]
fn a_plant_of_another_scenario_is_refused_naming_both() {
    let _machine = auvms_tests::machine_alone();
    let prefix = unique_prefix("announce-scenario");
    let dir = ScratchDir::new("announce-scenario");
    let mut controller = start_controller(&prefix, &dir, &["--scenario", "task1"]);
    let mut plant = start_plant(&prefix, &dir, &["--scenario", "task2"]);
    assert_refused(
        &mut controller,
        &mut plant,
        &[
            "the plant serves scenario \"task2\"",
            "this controller's scenario is \"task1\"",
        ],
    );
}

#[test]
fn a_lockstep_plant_is_refused_by_a_realtime_controller_naming_both_modes() {
    let _machine = auvms_tests::machine_alone();
    let prefix = unique_prefix("announce-mode");
    let dir = ScratchDir::new("announce-mode");
    let mut controller = start_controller(&prefix, &dir, &["--mode", "realtime"]);
    let mut plant = start_plant(&prefix, &dir, &["--mode", "lockstep"]);
    assert_refused(
        &mut controller,
        &mut plant,
        &["the plant runs in lockstep mode, this controller in realtime mode"],
    );
}

#[test]
fn a_plant_on_another_period_is_refused_naming_both_periods() {
    let _machine = auvms_tests::machine_alone();
    let prefix = unique_prefix("announce-rate");
    let dir = ScratchDir::new("announce-rate");
    // The default model at 2 ms instead of the controller's 1 ms.
    let model = plant_sim::DEFAULT_MODEL_TOML.replace("period_s = 0.001", "period_s = 0.002");
    assert_ne!(
        model,
        plant_sim::DEFAULT_MODEL_TOML,
        "the model's period line moved"
    );
    let model_path = dir.path().join("model-2ms.toml");
    std::fs::write(&model_path, model).unwrap();
    let plant_config = dir.path().join("plant.toml");
    std::fs::write(
        &plant_config,
        format!("model = {:?}\n", model_path.display().to_string()),
    )
    .unwrap();
    let mut controller = start_controller(&prefix, &dir, &[]);
    let mut plant = start_plant(
        &prefix,
        &dir,
        &["--config", &plant_config.display().to_string()],
    );
    assert_refused(
        &mut controller,
        &mut plant,
        &["the plant runs at a period of 2000000 ns, this controller at 1000000 ns"],
    );
}

/// A first state of a plant that runs no scenario (a hardware plant), published by hand; the
/// ports returned stay open while the controller reads it.
fn publish_hardware_state(prefix: &str) -> (PlantPorts, Instant) {
    let names = ServiceNames::new(prefix).unwrap();
    let plant = PlantPorts::open(&names, "hardware-plant").unwrap();
    let state = PlantState::at_rest(4242, 0, 1_000_000, auvms_runtime::clock::monotonic_now_ns());
    assert_eq!(
        state.announced.scenario_digest,
        PlantAnnouncement::NO_SCENARIO
    );
    plant.publish_state(&state).unwrap();
    (plant, Instant::now())
}

#[test]
fn a_plant_without_a_scenario_needs_the_controller_s_own_reference() {
    let _machine = auvms_tests::machine_alone();
    let prefix = unique_prefix("announce-none");
    let dir = ScratchDir::new("announce-none");
    let mut controller = start_controller(&prefix, &dir, &[]);
    let (_plant, published) = publish_hardware_state(&prefix);
    let status = controller.wait_exit(Duration::from_secs(10));
    let log = controller.stderr();
    assert_eq!(status.code(), Some(2), "{log}");
    assert!(published.elapsed() < REFUSED_WITHIN, "{log}");
    assert!(
        log.contains("the plant announces no scenario")
            && log.contains("reference_source = \"own_scenario\""),
        "{log}"
    );

    let prefix = unique_prefix("announce-own");
    let dir = ScratchDir::new("announce-own");
    let mut controller = start_controller(&prefix, &dir, &["--reference-source", "own_scenario"]);
    let _plant = publish_hardware_state(&prefix);
    controller.wait_for_log("run 4242 started", Duration::from_secs(10));
}

#[test]
fn law_and_gains_from_the_command_line_are_the_ones_served() {
    let _machine = auvms_tests::machine_shared();
    let prefix = unique_prefix("law-gains");
    let dir = ScratchDir::new("law-gains");
    let args = ["--law", "pid", "--gains", "paper"];
    let printed = Command::new(binary("auvms-controller"))
        .args(args)
        .arg("--print-config")
        .output()
        .unwrap();
    let printed = String::from_utf8(printed.stdout).unwrap();
    assert!(
        printed.starts_with("# law: pid; gains: paper (the built-in gains/paper.toml)"),
        "{printed}"
    );
    assert!(printed.contains("kind = \"pid\""), "{printed}");

    let mut controller = start_controller(&prefix, &dir, &args);
    // `--prefix` and `--json` after the verb, as before it.
    let status = Command::new(binary("auvms"))
        .args(["ctl", "status", "--prefix", &prefix, "--json"])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&status.stdout);
    assert!(status.status.success(), "{out}");
    let answer: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(answer["law"], "pid", "{out}");
    let message = answer["message"].as_str().unwrap_or_default();
    assert!(
        message.starts_with("gains: paper (the built-in gains/paper.toml)"),
        "{out}"
    );
    controller.signal(libc::SIGTERM);
    assert!(controller.wait_exit(Duration::from_secs(10)).success());
}
