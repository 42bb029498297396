//! MCAP telemetry files that the robotics tools people already use (Foxglove, the `mcap` CLI)
//! open: channels `/auvms/state`, `/auvms/command` and `/auvms/telemetry`, one message per
//! message sent over iceoryx2, JSON-encoded with a JSON Schema per channel.
//!
//! Each message's log time and publish time are its own `header.publish_time_ns`
//! (`CLOCK_MONOTONIC`, ns since the host booted: Foxglove shows them as dates in early 1970, and
//! the plot and raw-message panels read them as they are). The JSON mirrors the `ipc-types`
//! struct field by field, with the same names and units; each channel's schema is derived from
//! the JSON of a blank message, so the two cannot drift apart.
//!
//! The schema is not a `schemars` derive: a derive needs the trait on the `ipc-types` wire
//! structs (or a second copy of every field list), and what it emits is not the schema readers
//! get today: `format` and `minimum` keywords on every number, the header and the tick timing
//! as `$defs` behind `$ref`. Deriving the schema from the message's own JSON keeps both in one
//! place in thirty lines.
//!
//! Chunks are written as the file grows (1 MiB each, uncompressed), so a recorder that is killed
//! leaves a file that streaming readers read up to its last complete chunk.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

use auvms_eval::trace::Trace;
use ipc_types::{ControlCommand, Header, PlantState, Telemetry, TickTiming};
use serde_json::{json, Map, Value};

/// Topic of the plant's states.
pub const STATE_TOPIC: &str = "/auvms/state";
/// Topic of the controller's commands.
pub const COMMAND_TOPIC: &str = "/auvms/command";
/// Topic of the controller's per-tick telemetry.
pub const TELEMETRY_TOPIC: &str = "/auvms/telemetry";

/// Bytes of messages collected before a chunk is written out.
const CHUNK_BYTES: u64 = 1 << 20;

/// Why an MCAP file could not be written.
#[derive(Debug, thiserror::Error)]
pub enum McapError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: MCAP: {source}")]
    Mcap {
        path: PathBuf,
        source: mcap::McapError,
    },
}

/// An MCAP file being written.
pub struct McapLog<W: Write + Seek> {
    writer: mcap::Writer<W>,
    path: PathBuf,
    state: Channel,
    command: Channel,
    telemetry: Channel,
}

/// One channel's id and the sequence number of its next message.
struct Channel {
    id: u16,
    sequence: u32,
}

impl McapLog<BufWriter<File>> {
    /// Creates (or truncates) the file at `path`.
    pub fn create(path: &Path) -> Result<Self, McapError> {
        let file = File::create(path).map_err(|source| McapError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::new(BufWriter::new(file), path)
    }
}

impl<W: Write + Seek> McapLog<W> {
    /// Starts an MCAP file on `out`; `path` names it in errors.
    pub fn new(out: W, path: &Path) -> Result<Self, McapError> {
        let mcap_error = |source| McapError::Mcap {
            path: path.to_owned(),
            source,
        };
        let mut writer = mcap::WriteOptions::new()
            .profile("")
            .library(concat!("auvms ", env!("CARGO_PKG_VERSION")))
            .compression(None)
            .chunk_size(Some(CHUNK_BYTES))
            .create(out)
            .map_err(mcap_error)?;
        let mut channel = |topic: &str, name: &str, blank: Value| -> Result<Channel, McapError> {
            let schema = json_schema(name, &blank);
            let schema_id = writer
                .add_schema(name, "jsonschema", schema.to_string().as_bytes())
                .map_err(mcap_error)?;
            let id = writer
                .add_channel(schema_id, topic, "json", &BTreeMap::new())
                .map_err(mcap_error)?;
            Ok(Channel { id, sequence: 0 })
        };
        let blank_state = PlantState::at_rest(0, 0, 0, 0);
        let state = channel(STATE_TOPIC, "auvms.PlantState", state_json(&blank_state))?;
        let command = channel(
            COMMAND_TOPIC,
            "auvms.ControlCommand",
            command_json(&ControlCommand::default()),
        )?;
        let telemetry = channel(
            TELEMETRY_TOPIC,
            "auvms.Telemetry",
            telemetry_json(&auvms_eval::trace::blank_telemetry()),
        )?;
        Ok(Self {
            writer,
            path: path.to_owned(),
            state,
            command,
            telemetry,
        })
    }

    pub fn state(&mut self, state: &PlantState) -> Result<(), McapError> {
        let json = state_json(state);
        self.write(Topic::State, &state.header, &json)
    }

    pub fn command(&mut self, command: &ControlCommand) -> Result<(), McapError> {
        let json = command_json(command);
        self.write(Topic::Command, &command.header, &json)
    }

    pub fn telemetry(&mut self, telemetry: &Telemetry) -> Result<(), McapError> {
        let json = telemetry_json(telemetry);
        self.write(Topic::Telemetry, &telemetry.header, &json)
    }

    /// Writes the summary and index records and flushes; the file is complete after this.
    pub fn finish(mut self) -> Result<(), McapError> {
        let path = self.path.clone();
        self.writer.finish().map_err(|source| McapError::Mcap {
            path: path.clone(),
            source,
        })?;
        Ok(())
    }

    fn write(&mut self, topic: Topic, header: &Header, json: &Value) -> Result<(), McapError> {
        let channel = match topic {
            Topic::State => &mut self.state,
            Topic::Command => &mut self.command,
            Topic::Telemetry => &mut self.telemetry,
        };
        let message = mcap::records::MessageHeader {
            channel_id: channel.id,
            sequence: channel.sequence,
            log_time: header.publish_time_ns,
            publish_time: header.publish_time_ns,
        };
        channel.sequence = channel.sequence.wrapping_add(1);
        self.writer
            .write_to_known_channel(&message, json.to_string().as_bytes())
            .map_err(|source| McapError::Mcap {
                path: self.path.clone(),
                source,
            })
    }
}

/// Writes the trace's states, commands and telemetry as one MCAP file at `path`, merged in
/// publish-time order (so its chunks do not overlap in time, which readers seek fastest).
pub fn write_trace(trace: &Trace, path: &Path) -> Result<(), McapError> {
    let mut log = McapLog::create(path)?;
    let (mut s, mut c, mut t) = (0, 0, 0);
    let time = |h: &Header| h.publish_time_ns;
    loop {
        let next = [
            trace.states.get(s).map(|m| time(&m.header)),
            trace.commands.get(c).map(|m| time(&m.header)),
            trace.ticks.get(t).map(|m| time(&m.header)),
        ];
        let Some((which, _)) = next
            .iter()
            .enumerate()
            .filter_map(|(i, v)| v.map(|v| (i, v)))
            .min_by_key(|&(_, v)| v)
        else {
            break;
        };
        match which {
            0 => {
                log.state(&trace.states[s])?;
                s += 1;
            }
            1 => {
                log.command(&trace.commands[c])?;
                c += 1;
            }
            _ => {
                log.telemetry(&trace.ticks[t])?;
                t += 1;
            }
        }
    }
    log.finish()
}

#[derive(Clone, Copy)]
enum Topic {
    State,
    Command,
    Telemetry,
}

fn header_json(h: &Header) -> Value {
    json!({
        "protocol_version": h.protocol_version,
        "message_size": h.message_size,
        "run_id": h.run_id,
        "seq": h.seq,
        "publish_time_ns": h.publish_time_ns,
    })
}

/// `PlantState` as JSON, field by field (`ipc-types` documents names and units).
pub fn state_json(s: &PlantState) -> Value {
    json!({
        "header": header_json(&s.header),
        "sim_time_ns": s.sim_time_ns,
        "q": s.q,
        "qd": s.qd,
        "qdd_true": s.qdd_true,
        "disturbance_true": s.disturbance_true,
        "u_applied": s.u_applied,
        "last_round_trip_ns": s.last_round_trip_ns,
        "last_command_age_ns": s.last_command_age_ns,
        "flags": s.flags,
        "fresh_mask": s.fresh_mask,
        "q_true": s.q_true,
        "qd_true": s.qd_true,
    })
}

/// `ControlCommand` as JSON.
pub fn command_json(c: &ControlCommand) -> Value {
    json!({
        "header": header_json(&c.header),
        "state_seq": c.state_seq,
        "state_publish_time_ns": c.state_publish_time_ns,
        "u": c.u,
        "mode": c.mode,
        "actuators": actuators_json(&c.actuators),
    })
}

fn actuators_json(a: &ipc_types::ActuatorCommand) -> Value {
    json!({
        "wrench_demand": a.wrench_demand,
        "wrench_attained": a.wrench_attained,
        "thrusts_n": a.thrusts_n,
        "thruster_commands": a.thruster_commands,
        "joint_torques_n_m": a.joint_torques_n_m,
        "thruster_count": a.thruster_count,
        "saturation": a.saturation,
    })
}

fn timing_json(t: &TickTiming) -> Value {
    json!({
        "wake_latency_ns": t.wake_latency_ns,
        "compute_ns": t.compute_ns,
        "state_age_ns": t.state_age_ns,
        "round_trip_ns": t.round_trip_ns,
        "missed_deadlines": t.missed_deadlines,
        "stale_ticks": t.stale_ticks,
    })
}

/// `Telemetry` as JSON.
pub fn telemetry_json(t: &Telemetry) -> Value {
    json!({
        "header": header_json(&t.header),
        "state_seq": t.state_seq,
        "sim_time_ns": t.sim_time_ns,
        "reference_pos": t.reference_pos,
        "reference_vel": t.reference_vel,
        "reference_acc": t.reference_acc,
        "q": t.q,
        "qd": t.qd,
        "u": t.u,
        "z1": t.z1,
        "z2": t.z2,
        "z3": t.z3,
        "k": t.k,
        "w_o": t.w_o,
        "disturbance_true": t.disturbance_true,
        "timing": timing_json(&t.timing),
        "mode": t.mode,
        "mode_name": ipc_types::CommandMode::name_of(t.mode),
        "state_flags": t.state_flags,
        "law": t.law,
        "law_switches": t.law_switches,
        "fresh_mask": t.fresh_mask,
        "q_true": t.q_true,
        "qd_true": t.qd_true,
        "thrusts_n": t.thrusts_n,
        "thruster_count": t.thruster_count,
        "actuator_saturation": t.actuator_saturation,
    })
}

/// The JSON Schema of messages shaped like `example`: objects with every key required, fixed-
/// length arrays of numbers, integers where the example holds an integer.
fn json_schema(title: &str, example: &Value) -> Value {
    let mut schema = schema_of(example);
    if let Value::Object(map) = &mut schema {
        map.insert(
            "$schema".into(),
            json!("https://json-schema.org/draft/2020-12/schema"),
        );
        map.insert("title".into(), json!(title));
    }
    schema
}

fn schema_of(value: &Value) -> Value {
    match value {
        Value::Object(fields) => {
            let properties: Map<String, Value> = fields
                .iter()
                .map(|(k, v)| (k.clone(), schema_of(v)))
                .collect();
            let required: Vec<&String> = fields.keys().collect();
            json!({ "type": "object", "properties": properties, "required": required })
        }
        Value::Array(items) => json!({
            "type": "array",
            "items": items.first().map_or(json!({}), schema_of),
            "minItems": items.len(),
            "maxItems": items.len(),
        }),
        Value::Number(n) if n.is_f64() => json!({ "type": "number" }),
        Value::Number(_) => json!({ "type": "integer" }),
        Value::Bool(_) => json!({ "type": "boolean" }),
        Value::String(_) => json!({ "type": "string" }),
        Value::Null => json!({}),
    }
}
