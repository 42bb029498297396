//! The deployment as ROS 2 topics: `auvms-ros2` reads the controller's telemetry over real
//! iceoryx2 and publishes it on rmw_zenoh's wire, and peers nobody here wrote check it: a
//! Python `eclipse-zenoh` subscriber on the exact rmw_zenoh keys (built from the type hashes
//! the Python `rosbags` package computes) receives the samples and checks their attachments
//! and the liveliness tokens, and `rosbags` deserialises every payload.

use std::time::Duration;

use auvms_ipc::ControllerPorts;
use auvms_ros2::msgs;
use auvms_tests::{
    binary, free_port, python_peers_available, run_python_peer, unique_prefix, ChildGuard,
    ScratchDir,
};
use ipc_types::{CommandMode, Header, LawId, ServiceNames, Telemetry, CHANNELS};
use serde_json::Value;

const STARTUP: Duration = Duration::from_secs(20);
const DOMAIN_ID: u32 = 17;
const NAMESPACE: &str = "/auvms_test";
/// Samples the client checks per topic.
const SAMPLES: usize = 5;

/// A controller's tick with a known hull pose, arm state and command.
fn tick(seq: u64) -> Telemetry {
    let mut t = auvms_eval::trace::blank_telemetry();
    t.header = Header::new::<Telemetry>(4242, seq, auvms_runtime::clock::monotonic_now_ns());
    t.q = [1.0, 2.0, 3.0, 0.1, -0.2, 0.7, 0.25, -0.5, 0.75];
    t.qd = [0.3, -0.1, 0.2, 0.05, -0.02, 0.1, 0.01, 0.02, 0.03];
    t.u = [5.0, -2.0, 1.0, 0.5, 0.7, -0.3, 1.5, -2.5, 3.5];
    t.law = LawId::Ladrc as u32;
    t.timing.missed_deadlines = 4;
    // Two entries into SAFE in the first ticks.
    t.mode = if matches!(seq, 3..=5 | 9) {
        CommandMode::Safe as u32
    } else {
        CommandMode::Normal as u32
    };
    t
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("an array: {v}"))
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn assert_close(got: &[f64], expected: &[f64], what: &str) {
    assert_eq!(got.len(), expected.len(), "{what}");
    for (g, e) in got.iter().zip(expected) {
        assert!((g - e).abs() < 1e-12, "{what}: {got:?} vs {expected:?}");
    }
}

/// Runs the Python peers against the node at `endpoint` while the test publishes ticks.
fn run_client(endpoint: &str, controller: &ControllerPorts) -> Value {
    let mut seq = 0;
    let stdout = run_python_peer(
        "ros2_topics_client.py",
        &[
            endpoint,
            &DOMAIN_ID.to_string(),
            NAMESPACE,
            &SAMPLES.to_string(),
            "40",
        ],
        Duration::from_secs(90),
        || {
            controller.publish_telemetry(&tick(seq)).unwrap();
            seq += 1;
            std::thread::sleep(Duration::from_millis(1));
        },
    );
    serde_json::from_str(stdout.trim()).expect("one JSON line")
}

fn check_tokens(seen: &Value) {
    let tokens = seen["tokens"].as_array().unwrap();
    let nodes: Vec<&Value> = tokens.iter().filter(|t| t["entity"] == "NN").collect();
    let publishers: Vec<&Value> = tokens.iter().filter(|t| t["entity"] == "MP").collect();
    assert_eq!(nodes.len(), 1, "one node token: {tokens:?}");
    assert_eq!(publishers.len(), 4, "a token per topic: {tokens:?}");
    for token in tokens {
        assert_eq!(token["zid"], nodes[0]["zid"], "one session: {token}");
        assert_eq!(token["node_id"], nodes[0]["node_id"]);
        assert_eq!(token["namespace"], NAMESPACE);
        assert_eq!(token["node"], "auvms_ros2");
        assert_eq!(token["enclave"], "/");
    }
    let mut topics: Vec<&str> = publishers
        .iter()
        .map(|t| t["topic"].as_str().unwrap())
        .collect();
    topics.sort_unstable();
    let expected: Vec<String> = ["joint_states", "odom", "status", "wrench"]
        .iter()
        .map(|t| format!("{NAMESPACE}/{t}"))
        .collect();
    assert_eq!(topics, expected);
    for p in publishers {
        assert_eq!(p["qos"], "2::,10:,:,:,,", "best effort, keep last 10: {p}");
    }
}

fn check_messages(seen: &Value) {
    let first = |topic: &str| seen["topics"][topic]["samples"][0]["message"].clone();
    let t = tick(0);
    let joints = first("joint_states");
    assert_eq!(
        joints["name"],
        serde_json::json!(auvms_ros2::topics::JOINT_NAMES)
    );
    assert_eq!(floats(&joints["position"]), t.q[6..9]);
    assert_eq!(floats(&joints["velocity"]), t.qd[6..9]);
    assert_eq!(floats(&joints["effort"]), t.u[6..9]);

    let hull = |v: &[f64; CHANNELS]| -> [f64; 6] { std::array::from_fn(|i| v[i]) };
    let pose = auvms_ros2::frames::pose_to_ros(&hull(&t.q));
    let odom = first("odom");
    assert_eq!(
        (odom["frame_id"].as_str(), odom["child_frame_id"].as_str()),
        (Some("odom"), Some("base_link"))
    );
    assert_close(
        &floats(&odom["position"]),
        &[2.0, 1.0, -3.0],
        "ENU position",
    );
    let o = pose.orientation;
    assert_close(
        &floats(&odom["orientation"]),
        &[o.x, o.y, o.z, o.w],
        "orientation",
    );
    let twist = auvms_ros2::frames::twist_to_ros(&hull(&t.q), &hull(&t.qd));
    let l = twist.linear;
    assert_close(
        &floats(&odom["linear"]),
        &[l.x, l.y, l.z],
        "linear velocity",
    );

    let wrench = first("wrench");
    let w = auvms_ros2::frames::wrench_to_ros(&hull(&t.q), &hull(&t.u)).unwrap();
    assert_eq!(wrench["frame_id"], "base_link");
    assert_close(
        &floats(&wrench["force"]),
        &[w.force.x, w.force.y, w.force.z],
        "force",
    );
    assert_close(
        &floats(&wrench["torque"]),
        &[w.torque.x, w.torque.y, w.torque.z],
        "torque",
    );

    // The last status seen has counted both SAFE entries.
    let last = seen["topics"]["status"]["samples"]
        .as_array()
        .unwrap()
        .last()
        .unwrap();
    let status = &last["message"];
    assert_eq!(status["values"]["law"], "ladrc");
    assert_eq!(status["values"]["missed_deadlines"], "4");
    assert_eq!(status["values"]["safe_entries"], "2", "{status}");
    assert_eq!(status["level"], 0, "NORMAL is OK");
}

#[test]
fn python_peers_decode_every_topic_on_the_exact_rmw_zenoh_keys() {
    let _machine = auvms_tests::machine_shared();
    if !python_peers_available("zenoh, rosbags.typesys", "eclipse-zenoh rosbags") {
        return;
    }
    let prefix = unique_prefix("ros2-topics");
    let dir = ScratchDir::new("ros2-topics");
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let names = ServiceNames::new(&prefix).unwrap();
    // The test is the controller; the node observes its telemetry.
    let controller = ControllerPorts::open(&names, "test-controller").unwrap();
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
            "--rate-hz",
            "100",
        ],
        &dir.path().join("ros2.log"),
    );
    node.wait_for_log("publishing", STARTUP);
    let seen = run_client(&endpoint, &controller);
    eprintln!("the Python peers saw: {seen}");

    // rosbags' hashes, from its own definitions, are the ones in the keys and the tokens.
    for ty in [
        msgs::JOINT_STATE,
        msgs::ODOMETRY,
        msgs::WRENCH_STAMPED,
        msgs::DIAGNOSTIC_ARRAY,
    ] {
        assert_eq!(seen["hashes"][ty.ros_name], ty.hash, "{}", ty.ros_name);
    }
    for (topic, ty) in [
        ("joint_states", msgs::JOINT_STATE),
        ("status", msgs::DIAGNOSTIC_ARRAY),
    ] {
        assert_eq!(
            seen["topics"][topic]["key"],
            format!("{DOMAIN_ID}/auvms_test/{topic}/{}/{}", ty.dds_name, ty.hash)
        );
    }
    let gids: std::collections::BTreeSet<&str> = ["joint_states", "odom", "wrench", "status"]
        .iter()
        .map(|t| seen["topics"][t]["samples"][0]["gid"].as_str().unwrap())
        .collect();
    assert_eq!(gids.len(), 4, "a GID per publisher");
    check_tokens(&seen);
    check_messages(&seen);

    node.signal(libc::SIGTERM);
    assert!(
        node.wait_exit(Duration::from_secs(10)).success(),
        "{}",
        node.stderr()
    );
    assert!(node.stderr().contains("stopped:"), "{}", node.stderr());
}

#[test]
fn bad_arguments_exit_2_naming_the_option_and_its_range() {
    let _machine = auvms_tests::machine_shared();
    let dir = ScratchDir::new("ros2-bad-args");
    let prefix = unique_prefix("ros2-bad-args");
    for (args, needle) in [
        (
            vec!["--namespace", "auvms"],
            "namespace \"auvms\": it must start with '/'",
        ),
        (vec!["--namespace", "/a//b"], "namespace \"/a//b\""),
        (vec!["--node-name", "9lives"], "node name \"9lives\""),
        (
            vec!["--domain-id", "233"],
            "ROS domain id 233: expected 0 to 232",
        ),
        (
            vec!["--rate-hz", "0"],
            "publish rate 0 Hz: expected (0, 1000]",
        ),
        (vec!["--connect", "udp/127.0.0.1:7447"], "tcp only"),
    ] {
        let mut all = vec!["--prefix", prefix.as_str()];
        all.extend_from_slice(&args);
        let mut node = ChildGuard::spawn(&binary("auvms-ros2"), &all, &dir.path().join("bad.log"));
        let status = node.wait_exit(Duration::from_secs(20));
        assert_eq!(status.code(), Some(2), "{args:?}: {}", node.stderr());
        assert!(
            node.stderr().contains(needle),
            "{args:?}: {}",
            node.stderr()
        );
    }
}
