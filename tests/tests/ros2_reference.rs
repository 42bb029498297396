//! A hull and an arm reference from ROS 2 drive a realtime run: a Python `eclipse-zenoh`
//! publisher nobody here wrote publishes geometry_msgs/PoseStamped (in `odom`, ENU) and
//! sensor_msgs/JointState on the exact rmw_zenoh keys, serialised by `rosbags`, with rmw_zenoh's
//! attachment; the real `auvms-ros2 --references` converts and forwards them over iceoryx2 to
//! the real `auvms-controller --reference-source external`, which serves the real plant. The
//! controller's reference moves to the published pose (in NED) at its rate limit and the
//! vehicle heads for it; malformed samples are dropped and counted, one beyond the box is
//! refused, and the last good reference is held when they stop.

use std::time::Duration;

use auvms_tests::{
    binary, free_port, python_peers_available, run_python_peer, unique_prefix, ChildGuard,
    ScratchDir, TelemetryRecorder,
};
use serde_json::Value;

const RUN_ID: u64 = 2828;
const DOMAIN_ID: u32 = 23;
const NAMESPACE: &str = "/auvms_ref";
/// The published hull reference, NED m and heading rad: near Task I's start.
const TARGET_NED: [f64; 3] = [0.4, -4.4, -2.7];
const HEADING_RAD: f64 = 0.2;
/// The arm reference, rad.
const JOINTS: [f64; 3] = [1.147, 0.424, 0.399];
/// The hull's rate limit in the test's config, m/s.
const MAX_SPEED: f64 = 0.5;

const CONFIG: &str = "reference_source = \"external\"\n\
    [external_reference]\n\
    stale_after_ms = 300\n\
    max_rate = [0.5, 0.5, 0.5, 0.3, 0.3, 0.5, 0.5, 0.5, 0.5]\n\
    position_min_m = [-20.0, -20.0, -20.0]\n\
    position_max_m = [20.0, 20.0, 20.0]\n";

fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

#[test]
fn a_ros2_pose_reference_moves_the_controllers_reference_and_the_vehicle() {
    let _machine = auvms_tests::machine_alone();
    if !python_peers_available("zenoh, rosbags.typesys, numpy", "eclipse-zenoh rosbags") {
        return;
    }
    let prefix = unique_prefix("ros2-reference");
    let dir = ScratchDir::new("ros2-reference");
    let config = dir.path().join("controller.toml");
    std::fs::write(&config, CONFIG).unwrap();
    let timing = dir.path().join("timing");
    let mut controller = ChildGuard::spawn(
        &binary("auvms-controller"),
        &[
            "--config",
            config.to_str().unwrap(),
            "--prefix",
            &prefix,
            "--runs",
            "1",
            "--output-dir",
            timing.to_str().unwrap(),
        ],
        &dir.path().join("controller.log"),
    );
    controller.wait_for_log("serving realtime", Duration::from_secs(10));
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let mut node = ChildGuard::spawn(
        &binary("auvms-ros2"),
        &[
            "--prefix",
            &prefix,
            "--listen",
            &endpoint,
            "--domain-id",
            &DOMAIN_ID.to_string(),
            "--namespace",
            NAMESPACE,
            "--references",
        ],
        &dir.path().join("ros2.log"),
    );
    node.wait_for_log("forwarding references", Duration::from_secs(20));
    let mut recorder = TelemetryRecorder::new(&prefix);
    let mut plant = ChildGuard::spawn(
        &binary("auvms-plant"),
        &[
            "serve",
            "--prefix",
            &prefix,
            "--duration-s",
            "4",
            "--run-id",
            &RUN_ID.to_string(),
        ],
        &dir.path().join("plant.log"),
    );
    recorder.record_until(Duration::from_secs(20), |t| !t.is_empty());
    assert!(!recorder.samples.is_empty(), "{}", controller.stderr());

    // ENU = (y, x, -z) of NED; ENU yaw = 90 deg - heading.
    let plan = serde_json::json!({
        "hull_enu": [TARGET_NED[1], TARGET_NED[0], -TARGET_NED[2]],
        "yaw_enu": std::f64::consts::FRAC_PI_2 - HEADING_RAD,
        "joints": JOINTS,
        "good_s": 1.2,
        "out_of_box_enu": [TARGET_NED[1], TARGET_NED[0], 50.0],
    });
    let stdout = run_python_peer(
        "ros2_reference_publisher.py",
        &[
            &endpoint,
            &DOMAIN_ID.to_string(),
            NAMESPACE,
            &plan.to_string(),
        ],
        Duration::from_secs(60),
        || {
            recorder.drain();
            std::thread::sleep(Duration::from_millis(1));
        },
    );
    let published: Value = serde_json::from_str(stdout.trim()).expect("one JSON line");
    assert!(
        plant.wait_exit(Duration::from_secs(20)).success(),
        "{}",
        plant.stderr()
    );
    recorder.drain();
    assert!(
        controller.wait_exit(Duration::from_secs(10)).success(),
        "{}",
        controller.stderr()
    );
    node.signal(libc::SIGTERM);
    assert!(
        node.wait_exit(Duration::from_secs(10)).success(),
        "{}",
        node.stderr()
    );

    // The node subscribes on rosbags' hashes, and says so in its MS tokens.
    for (topic, ty) in [
        ("hull_reference", auvms_ros2::msgs::POSE_STAMPED),
        ("arm_reference", auvms_ros2::msgs::JOINT_STATE),
    ] {
        assert_eq!(published["hashes"][ty.ros_name], ty.hash);
        let token = published["tokens"]
            .as_array()
            .unwrap()
            .iter()
            .find(|t| t["topic"] == format!("{NAMESPACE}/{topic}"))
            .unwrap_or_else(|| panic!("no MS token for {topic}: {published}"));
        assert_eq!(token["type"], ty.dds_name);
        assert_eq!(token["hash"], ty.hash);
    }

    let run: Vec<_> = recorder
        .samples
        .iter()
        .filter(|t| t.header.run_id == RUN_ID)
        .collect();
    let first = run.first().expect("the run's telemetry");
    let last = run.last().unwrap();
    // Before any reference: the run's first state held.
    assert_eq!(
        first.reference_pos, first.q,
        "the first tick holds the start"
    );
    assert_eq!(first.reference_vel, [0.0; 9]);
    // At the end: the published pose and joints, converted, held after the malformed ones.
    let mut expected = [0.0; 9];
    expected[..3].copy_from_slice(&TARGET_NED);
    expected[5] = HEADING_RAD;
    expected[6..].copy_from_slice(&JOINTS);
    for (i, (got, want)) in last.reference_pos.iter().zip(expected).enumerate() {
        assert!((got - want).abs() < 1e-9, "channel {i}: {got} vs {want}");
    }
    // Rate-limited all the way.
    for t in &run {
        for i in 0..3 {
            assert!(
                t.reference_vel[i].abs() <= MAX_SPEED + 1e-9,
                "tick {}: {:?}",
                t.header.seq,
                t.reference_vel
            );
        }
    }
    // The vehicle heads for it.
    let (start, end) = (
        distance(&first.q[..3], &TARGET_NED),
        distance(&last.q[..3], &TARGET_NED),
    );
    assert!(
        end < 0.5 * start,
        "from {start} m to {end} m off the reference"
    );

    let summary: Value = serde_json::from_str(
        &std::fs::read_to_string(timing.join(format!("run-{RUN_ID}")).join("summary.json"))
            .unwrap(),
    )
    .unwrap();
    let counts = &summary["external_reference"];
    let count = |k: &str| {
        counts[k]
            .as_u64()
            .unwrap_or_else(|| panic!("{k}: {summary}"))
    };
    assert!(count("accepted") >= 20, "{counts}");
    assert_eq!(count("rejected"), 1, "the pose beyond the box: {counts}");
    assert_eq!(
        count("dropped_at_source"),
        4,
        "the malformed samples: {counts}"
    );
    assert!(
        count("stale_entries") >= 1,
        "held once they stopped: {counts}"
    );
    assert!(count("stale_ticks") > 0, "{counts}");
    assert!(
        controller.stderr().contains("external reference refused"),
        "{}",
        controller.stderr()
    );
    assert!(
        node.stderr().contains("frame_id \"map\""),
        "{}",
        node.stderr()
    );
}
