//! The example of docs/scenarios.md is a valid scenario, so the page cannot go stale.

use std::path::Path;

use auvms_scenario::Scenario;

#[test]
fn the_example_scenario_of_the_docs_parses_and_validates() {
    let page = include_str!("../../docs/scenarios.md");
    let start = page.find("```toml\n").expect("a toml block") + "```toml\n".len();
    let end = start + page[start..].find("```").expect("the block's end");
    let path = Path::new("docs/scenarios.md");
    let scenario: Scenario = auvms_config::parse_toml(&page[start..end], path).unwrap();
    scenario.validate().unwrap();
    assert_eq!(scenario.name, "my_scenario");
    assert!(scenario.sensors.is_some() && !scenario.payload.is_empty());
    assert!(scenario.vehicle().unwrap().is_some());
}
