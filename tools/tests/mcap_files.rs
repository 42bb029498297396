//! A run's MCAP file reads back in readers nobody here wrote: the `mcap` crate's reader, and the
//! Python `mcap` package (installed by `.ci/run`; required when `CI` is set), with one message
//! per tick on each channel.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

const AUVMS: &str = env!("CARGO_BIN_EXE_auvms");

/// Ticks of Task I: 15 s at 1 kHz and the initial state.
const TASK1_TICKS: usize = 15_001;
const TOPICS: [&str; 3] = ["/auvms/state", "/auvms/command", "/auvms/telemetry"];

fn counts_by_topic(path: &Path) -> BTreeMap<String, usize> {
    let bytes = std::fs::read(path).unwrap();
    let mut counts = BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        let json: serde_json::Value = serde_json::from_slice(&message.data)
            .unwrap_or_else(|e| panic!("{}: not JSON: {e}", message.channel.topic));
        assert!(json["header"]["run_id"].as_u64().unwrap() != 0);
        let schema = message
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        assert_eq!(schema.encoding, "jsonschema");
        *counts.entry(message.channel.topic.clone()).or_insert(0) += 1;
    }
    counts
}

const PYTHON_READER: &str = r#"
import json, sys
from collections import Counter
from mcap.reader import make_reader
counts = Counter()
with open(sys.argv[1], "rb") as f:
    reader = make_reader(f)
    summary = reader.get_summary()
    for schema, channel, message in reader.iter_messages(log_time_order=True):
        assert schema.encoding == "jsonschema", schema.encoding
        json.loads(message.data)
        counts[channel.topic] += 1
print(json.dumps(counts))
"#;

/// The counts the Python `mcap` package reads, or `None` when it is not installed here (only
/// outside CI).
fn python_counts(path: &Path) -> Option<BTreeMap<String, usize>> {
    let probe = Command::new("python3").args(["-c", "import mcap"]).output();
    if !probe.is_ok_and(|o| o.status.success()) {
        assert!(
            std::env::var_os("CI").is_none(),
            "the Python mcap package is not installed in CI (.ci/run installs it)"
        );
        eprintln!("skipping the Python reader: `pip install mcap` to run it");
        return None;
    }
    let output = Command::new("python3")
        .args(["-c", PYTHON_READER, path.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    Some(serde_json::from_slice(&output.stdout).unwrap())
}

#[test]
fn a_task1_run_writes_an_mcap_with_one_message_per_tick_on_each_channel() {
    let dir = tempfile::tempdir().unwrap();
    let output = Command::new(AUVMS)
        .args([
            "run",
            "task1",
            "--mode",
            "lockstep",
            "--controller",
            "pid",
            "--out",
        ])
        .arg(dir.path())
        .env("AUVMS_NO_BUILD", "1")
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let path = dir.path().join("telemetry_pid.mcap");
    let counts = counts_by_topic(&path);
    for topic in TOPICS {
        assert_eq!(counts.get(topic), Some(&TASK1_TICKS), "{topic}: {counts:?}");
    }
    if let Some(python) = python_counts(&path) {
        assert_eq!(python, counts, "the Python reader disagrees");
    }
}
