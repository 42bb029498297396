//! The daemon step's scenario: Task I cut to the step's length.

use std::path::Path;
use std::time::Duration;

use auvms_bench::daemon_run::scenario_of_length;

#[test]
fn a_short_step_runs_task_one_without_the_payload_events_beyond_its_end() {
    const SHORT: Duration = Duration::from_secs(2);
    let text = scenario_of_length(SHORT).unwrap();
    let scenario =
        auvms_config::parse_toml::<auvms_scenario::Scenario>(&text, Path::new("bench scenario"))
            .unwrap();
    scenario.validate().unwrap();
    assert_eq!(scenario.duration_s, SHORT.as_secs_f64());
    assert!(scenario.payload.is_empty());
}
