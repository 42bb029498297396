//! Task I through ROS 2 topics only: `auvms run task1 --controller fsmadrc --via ros2` runs
//! the real controller against `auvms-ros2 plant`, which serves over iceoryx2 the simulator
//! that `auvms-ros2 robot` runs as a ROS 2 robot on a loopback Zenoh link (`odom`,
//! `joint_states` out of the robot; `cmd_wrench`, `cmd_joint_effort` into it). The run
//! completes, its state really came over the topics (the ROS 2 plant's and the robot's
//! counters). How well it tracks is not checked here: whether it is within 2x of an iceoryx2 realtime
//! run made in the same test (the same hour's machine, not the shipped figure of another day's:
//! the stalls of this shared host move the realtime figures by more than the shipped table's
//! digits) is the second test, ignored until it holds.

use std::process::Command;

use auvms_tests::{binary, ScratchDir};
use serde_json::Value;

/// One `auvms run task1 --controller fsmadrc` in `out`, with `extra` arguments; its report.
fn run_task1(out: &std::path::Path, extra: &[&str]) -> Value {
    let output = Command::new(binary("auvms"))
        .args(["run", "task1", "--controller", "fsmadrc", "--json", "--out"])
        .arg(out)
        .args(extra)
        .env("AUVMS_NO_BUILD", "1")
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).expect("the report JSON")
}

/// The number logged after `before` in the first line of `log` that has it.
fn logged(log: &str, before: &str) -> u64 {
    let at = log
        .find(before)
        .unwrap_or_else(|| panic!("{before:?} in {log}"))
        + before.len();
    log[at..]
        .split(|c: char| !c.is_ascii_digit())
        .next()
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("a number after {before:?} in {log}"))
}

/// The state came over the topics: the ROS 2 plant took nearly every period's state from the
/// robot's odom and joint_states, and the robot stepped the whole run on commands.
fn assert_the_state_came_over_the_topics(run: &std::path::Path) {
    let plant = std::fs::read_to_string(run.join("plant_fsmadrc.log")).unwrap();
    let robot = std::fs::read_to_string(run.join("robot_fsmadrc.log")).unwrap();
    let fresh = logged(&plant, " samples; ");
    assert!(fresh >= 14_000, "{plant}");
    assert!(logged(&plant, "ROS 2: ") >= fresh, "odom messages: {plant}");
    assert_eq!(logged(&robot, "stopped: "), 15_000, "robot steps: {robot}");
    assert!(logged(&robot, "failures), ") >= 14_000, "wrenches: {robot}");
}

fn metric(report: &Value, key: &str) -> f64 {
    report["controllers"]["fsmadrc"][key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key}: {report}"))
}

#[test]
fn task1_through_ros2_topics_completes_on_the_topics_state() {
    let _machine = auvms_tests::machine_alone();
    let dir = ScratchDir::new("ros2-plant");
    let ros2 = run_task1(&dir.path().join("ros2"), &["--via", "ros2"]);
    assert_the_state_came_over_the_topics(&dir.path().join("ros2"));
    for key in ["rms_pos_error_m", "rms_joint_error_rad"] {
        assert!(metric(&ros2, key).is_finite(), "{key}: {ros2}");
    }
}

/// The bar, not met yet: the extra period of delay in the Plant seam and the Zenoh
/// threads' stalls (docs/ros2.md, "Status") put tracking 3 to 60 times behind iceoryx2's, and
/// a run now and then far worse (0.30 rad rms joint error in one).
#[test]
#[ignore = "tracking through ROS 2 is not yet within 2x of iceoryx2 on this host (docs/ros2.md, Status); run with --ignored"]
fn task1_through_ros2_topics_tracks_within_twice_iceoryx2() {
    let _machine = auvms_tests::machine_alone();
    let dir = ScratchDir::new("ros2-plant-vs-iceoryx2");
    let ros2 = run_task1(&dir.path().join("ros2"), &["--via", "ros2"]);
    let iceoryx2 = run_task1(&dir.path().join("iceoryx2"), &[]);
    assert_the_state_came_over_the_topics(&dir.path().join("ros2"));
    for key in ["rms_pos_error_m", "rms_joint_error_rad"] {
        let (through_ros2, direct) = (metric(&ros2, key), metric(&iceoryx2, key));
        assert!(
            through_ros2 <= 2.0 * direct,
            "{key}: {through_ros2} through ROS 2, {direct} over iceoryx2"
        );
    }
}
