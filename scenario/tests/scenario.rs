//! The shipped scenarios parse and validate; bad scenarios name the offending key.

use auvms_config::{parse_toml, ConfigError};
use auvms_scenario::{builtin, load_scenario, Scenario};
use std::path::Path;

fn parse(text: &str) -> Result<Scenario, ConfigError> {
    let scenario: Scenario = parse_toml(text, Path::new("test.toml"))?;
    scenario.validate()?;
    Ok(scenario)
}

#[test]
fn builtin_tasks_load() {
    let task1 = load_scenario("task1").unwrap();
    assert_eq!(task1.name, "task1");
    assert_eq!(task1.payload.len(), 1);
    let task2 = load_scenario("task2").unwrap();
    assert_eq!(task2.duration_s, 5.0);
}

#[test]
fn an_unknown_key_is_refused_by_name() {
    let text = format!("{}\nbogus_key = 3\n", builtin::TASK1_TOML);
    let err = parse(&text).unwrap_err().to_string();
    assert!(err.contains("bogus_key"), "{err}");
}

#[test]
fn a_negative_payload_mass_is_refused_by_key() {
    let text = builtin::TASK1_TOML.replace("mass_kg = 3.25", "mass_kg = -3.25");
    let err = parse(&text).unwrap_err().to_string();
    assert!(err.contains("payload[0].mass_kg"), "{err}");
}

#[test]
fn waypoint_times_must_increase() {
    let text = builtin::TASK1_TOML.replacen(
        "times_s = [0.0, 5.0, 10.0, 15.0]",
        "times_s = [0.0, 5.0, 5.0, 15.0]",
        1,
    );
    let err = parse(&text).unwrap_err().to_string();
    assert!(err.contains("reference[0].times_s[2]"), "{err}");
}

#[test]
fn a_missing_file_names_the_path() {
    let err = load_scenario("/nonexistent/scenario.toml")
        .unwrap_err()
        .to_string();
    assert!(err.contains("/nonexistent/scenario.toml"), "{err}");
}

#[test]
fn a_reference_with_one_channel_missing_is_refused_by_key() {
    // The last channel's `[[reference]]` table left out: eight trajectories for nine channels.
    let last = builtin::TASK1_TOML.rfind("[[reference]]").unwrap();
    let end = last + builtin::TASK1_TOML[last..].find("\n\n").unwrap();
    let text = format!(
        "{}{}",
        &builtin::TASK1_TOML[..last],
        &builtin::TASK1_TOML[end..]
    );
    let err = parse(&text).unwrap_err().to_string();
    assert!(
        err.contains("key `reference`") && err.contains("8"),
        "{err}"
    );
}

/// Task I with `actuation` (a TOML table body) inserted before `[initial]`.
fn task1_with_actuation(actuation: &str) -> String {
    builtin::TASK1_TOML.replacen("\n[initial]", &format!("\n{actuation}\n[initial]"), 1)
}

const FAILURE: &str = "[[actuation.failures]]\nthruster = 7\nat_s = 7.0\nefficiency = 0.0\nknown_to_allocator = true\n";

#[test]
fn the_shipped_thruster_scenarios_load_with_their_vehicle() {
    for name in [
        "task1_thrusters",
        "task2_thrusters",
        "task1_thruster_failure",
    ] {
        let path = format!("{}/../scenarios/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        let scenario = load_scenario(&path).unwrap();
        let vehicle = scenario.vehicle().unwrap().expect("a vehicle");
        assert_eq!(vehicle.thrusters.len(), 8, "{name}");
    }
    assert!(load_scenario("task1").unwrap().vehicle().unwrap().is_none());
    let ideal = parse(&task1_with_actuation("[actuation]\nvehicle = \"ideal\"\n")).unwrap();
    assert!(ideal.vehicle().unwrap().is_none());
}

#[test]
fn a_bad_actuation_names_the_key_the_value_and_the_range() {
    let refused = |actuation: &str| {
        parse(&task1_with_actuation(actuation))
            .unwrap_err()
            .to_string()
    };
    let err = refused("[actuation]\nvehicle = \"no_such_vehicle\"\n");
    assert!(
        err.contains("actuation.vehicle")
            && err.contains("no_such_vehicle")
            && err.contains("paper_8_vectored"),
        "{err}"
    );
    let err = refused(&format!(
        "[actuation]\nvehicle = \"paper_8_vectored\"\n{}",
        FAILURE.replace("thruster = 7", "thruster = 8")
    ));
    assert!(
        err.contains("actuation.failures[0].thruster")
            && err.contains("= 8")
            && err.contains("0..=7"),
        "{err}"
    );
    let err = refused(&format!(
        "[actuation]\nvehicle = \"paper_8_vectored\"\n{}",
        FAILURE.replace("efficiency = 0.0", "efficiency = 1.5")
    ));
    assert!(err.contains("actuation.failures[0].efficiency"), "{err}");
    let err = refused(&format!(
        "[actuation]\nvehicle = \"paper_8_vectored\"\n{}",
        FAILURE.replace("at_s = 7.0", "at_s = 16.0")
    ));
    assert!(err.contains("actuation.failures[0].at_s"), "{err}");
    let err = refused(&format!("[actuation]\nvehicle = \"ideal\"\n{FAILURE}"));
    assert!(err.contains("actuation.failures"), "{err}");
}
