//! `auvms ctl`: a running controller's status, a live law switch, a live setting, over its
//! control service (`{prefix}/controller/control`). A thin client: the controller validates
//! and answers; this prints the answer.

use std::time::Duration;

use auvms_ipc::{ControlClient, ControlError};
use ipc_types::{ControlRequest, ControlResponse, ControlStatus, LawId, ServiceNames};
use serde_json::json;

use crate::commands::{CtlArgs, CtlOp};

/// Why `auvms ctl` failed; every one exits with status 2.
#[derive(Debug, thiserror::Error)]
pub enum CtlError {
    #[error("unknown law {0:?} (allowed: fsmadrc, smadrc, ladrc, pid, cflc)")]
    UnknownLaw(String),
    #[error("expected KEY=VALUE with a number as VALUE, got {0:?}")]
    BadAssignment(String),
    #[error("service prefix: {0}")]
    Prefix(#[from] ipc_types::ServiceNameError),
    #[error(transparent)]
    Control(#[from] ControlError),
    #[error("the controller refused: {message}")]
    Refused { message: String, json: String },
}

/// Runs the request `args` asks for; prints the controller's answer.
pub fn run(args: &CtlArgs) -> Result<(), CtlError> {
    let request = match &args.op {
        CtlOp::Status => ControlRequest::status(1),
        CtlOp::Switch { law } => ControlRequest::switch(
            1,
            LawId::from_name(law).ok_or_else(|| CtlError::UnknownLaw(law.clone()))?,
        ),
        CtlOp::Set { assignment } => {
            let (key, value) = assignment
                .split_once('=')
                .and_then(|(k, v)| Some((k.trim(), v.trim().parse::<f64>().ok()?)))
                .ok_or_else(|| CtlError::BadAssignment(assignment.clone()))?;
            ControlRequest::set(1, key, value)
        }
    };
    let names = ServiceNames::new(&args.prefix)?;
    let node_name = format!("auvms-ctl-{}", std::process::id());
    let client = ControlClient::open(&names, &node_name)?;
    let response = client.request(&request, Duration::from_millis(args.timeout_ms))?;
    let json = response_json(&response).to_string();
    if response.status != ControlStatus::Ok as u32 {
        return Err(CtlError::Refused {
            message: response.message().to_owned(),
            json,
        });
    }
    if args.json {
        println!("{json}");
    } else {
        if !response.message().is_empty() {
            println!("{}", response.message());
        }
        println!("{}", describe(&response));
    }
    Ok(())
}

fn law_name(id: u32) -> &'static str {
    LawId::from_u32(id).map_or("unknown", LawId::name)
}

/// The answer in a few lines.
pub fn describe(r: &ControlResponse) -> String {
    let run = if r.live == 1 {
        format!("run {}, tick {}", r.header.run_id, r.tick)
    } else {
        "no run (waiting for a plant)".to_owned()
    };
    format!(
        "law {law}, {run}, {safe}\n\
         law switches {switches}, stale_after_ticks {stale}\n\
         ticks {ticks}, missed deadlines {missed}, stale ticks {stale_ticks}, SAFE entries \
         {entries}, SAFE ticks {safe_ticks}, refused states {rejected}, clamped commands \
         {clamped}, non-finite commands {non_finite}",
        law = law_name(r.law),
        safe = if r.safe == 1 { "SAFE" } else { "not SAFE" },
        switches = r.law_switches,
        stale = r.stale_after_ticks,
        ticks = r.ticks,
        missed = r.missed_deadlines,
        stale_ticks = r.stale_ticks,
        entries = r.safe_entries,
        safe_ticks = r.safe_ticks,
        rejected = r.rejected_states,
        clamped = r.clamped_commands,
        non_finite = r.non_finite_commands,
    )
}

/// The answer as JSON.
pub fn response_json(r: &ControlResponse) -> serde_json::Value {
    let status = match ControlStatus::from_u32(r.status) {
        Some(ControlStatus::Ok) => "ok",
        Some(ControlStatus::UnknownLaw) => "unknown_law",
        Some(ControlStatus::UnknownKey) => "unknown_key",
        Some(ControlStatus::BadValue) => "bad_value",
        Some(ControlStatus::BadRequest) | None => "bad_request",
    };
    json!({
        "status": status,
        "message": r.message(),
        "law": law_name(r.law),
        "live": r.live == 1,
        "run_id": r.header.run_id,
        "tick": r.tick,
        "safe": r.safe == 1,
        "law_switches": r.law_switches,
        "stale_after_ticks": r.stale_after_ticks,
        "counters": {
            "ticks": r.ticks,
            "missed_deadlines": r.missed_deadlines,
            "stale_ticks": r.stale_ticks,
            "safe_ticks": r.safe_ticks,
            "safe_entries": r.safe_entries,
            "rejected_states": r.rejected_states,
            "clamped_commands": r.clamped_commands,
            "non_finite_commands": r.non_finite_commands,
        },
    })
}
