//! The MCAP log: each channel's JSON Schema, and a written file read back.

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;

use auvms_record::mcap::{McapLog, COMMAND_TOPIC, STATE_TOPIC, TELEMETRY_TOPIC};
use ipc_types::{ControlCommand, Header, PlantState};
use serde_json::{json, Value};

/// A command whose every field is zero but its header's.
fn command(header: Header) -> ControlCommand {
    ControlCommand {
        header,
        ..ControlCommand::default()
    }
}

#[test]
fn a_state_schema_names_every_field_and_fixes_the_array_lengths() {
    let mut bytes = Cursor::new(Vec::new());
    let mut log = McapLog::new(&mut bytes, Path::new("test.mcap")).unwrap();
    log.state(&PlantState::at_rest(1, 2, 1_000_000, 3)).unwrap();
    log.finish().unwrap();
    let buffer = bytes.into_inner();
    let message = mcap::MessageStream::new(&buffer)
        .unwrap()
        .next()
        .expect("one message")
        .unwrap();
    assert_eq!(message.channel.topic, STATE_TOPIC);
    let data = &message.channel.schema.as_ref().expect("a schema").data;
    let schema: Value = serde_json::from_slice(data).unwrap();
    assert_eq!(schema["properties"]["q"]["minItems"], 9);
    assert_eq!(schema["properties"]["q"]["items"]["type"], "number");
    assert_eq!(
        schema["properties"]["header"]["properties"]["seq"]["type"],
        "integer"
    );
    let required = schema["required"].as_array().unwrap();
    assert!(required.contains(&json!("u_applied")));
    assert!(required.contains(&json!("fresh_mask")));
    assert_eq!(schema["properties"]["q_true"]["maxItems"], 9);
    assert_eq!(schema["properties"]["fresh_mask"]["type"], "integer");
}

#[test]
fn a_written_file_reads_back_with_one_message_per_call_on_each_channel() {
    let mut bytes = Cursor::new(Vec::new());
    let mut log = McapLog::new(&mut bytes, Path::new("test.mcap")).unwrap();
    for seq in 0..5 {
        let state = PlantState::at_rest(7, seq, 1_000_000, 100 + seq);
        log.state(&state).unwrap();
        log.command(&command(Header::new::<ControlCommand>(7, seq, 200 + seq)))
            .unwrap();
    }
    log.finish().unwrap();
    let buffer = bytes.into_inner();
    let mut counts = BTreeMap::new();
    for message in mcap::MessageStream::new(&buffer).unwrap() {
        let message = message.unwrap();
        let decoded: Value = serde_json::from_slice(&message.data).unwrap();
        assert_eq!(decoded["header"]["run_id"], 7);
        *counts.entry(message.channel.topic.clone()).or_insert(0) += 1;
    }
    assert_eq!(counts.get(STATE_TOPIC), Some(&5));
    assert_eq!(counts.get(COMMAND_TOPIC), Some(&5));
    assert_eq!(counts.get(TELEMETRY_TOPIC), None);
}
