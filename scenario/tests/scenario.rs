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
