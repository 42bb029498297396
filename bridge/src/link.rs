//! The Zenoh side: the session, the key expressions and the QoS of each stream.
//!
//! Keys of the deployment named `name` (by default the iceoryx2 service prefix):
//!
//! | key | from | to | QoS |
//! |---|---|---|---|
//! | `auvms/{name}/state` | plant's host | controller's host | real-time priority, express, drop when congested |
//! | `auvms/{name}/command` | controller's host | plant's host | real-time priority, express, drop when congested |
//! | `auvms/{name}/telemetry` | controller's host | plant's host | data priority, batched, drop when congested |
//! | `auvms/{name}/bridge/{plant,controller}` | liveliness token of each side's bridge | | |
//!
//! Latest value is kept at both ends: a publisher whose link is congested drops the message
//! instead of queueing it (`CongestionControl::Drop`), and the receiving bridge holds only the
//! newest state or command (a ring of one), so nothing grows behind a slow link; telemetry gets
//! a ring of [`TELEMETRY_RING`] samples, so a burst survives but a stalled reader never blocks
//! the link.
//!
//! The session is a Zenoh peer with multicast scouting off: it reaches exactly the endpoints
//! given (`--listen`, `--connect`), and retries a lost `--connect` endpoint every
//! [`RETRY_INIT_MS`] ms, backing off to [`RETRY_MAX_MS`] ms.

use std::str::FromStr;

use zenoh::config::EndPoint;
use zenoh::handlers::{RingChannel, RingChannelHandler};
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::sample::Sample;
use zenoh::Wait;

use crate::BridgeError;

/// Telemetry samples the receiving bridge holds for its writer thread: 4 s at 1 kHz.
pub const TELEMETRY_RING: usize = 4096;
/// First retry of a lost `--connect` endpoint, ms.
pub const RETRY_INIT_MS: u64 = 100;
/// Longest wait between retries, ms.
pub const RETRY_MAX_MS: u64 = 1000;

/// The key expressions of one deployment.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Keys {
    pub state: String,
    pub command: String,
    pub telemetry: String,
    pub plant_bridge: String,
    pub controller_bridge: String,
}

impl Keys {
    /// The keys of the deployment `name`; refused when `auvms/{name}` is not a plain Zenoh
    /// key (no wildcards, no empty chunks).
    pub fn new(name: &str) -> Result<Self, BridgeError> {
        let bad = |reason: String| BridgeError::Key {
            name: name.to_owned(),
            reason,
        };
        if name.is_empty() {
            return Err(bad("it is empty".to_owned()));
        }
        if let Some(c) = name.chars().find(|c| matches!(c, '*' | '$' | '?' | '#')) {
            return Err(bad(format!("{c:?} is not allowed in a plain key")));
        }
        let base = format!("auvms/{name}");
        zenoh::key_expr::KeyExpr::try_from(base.clone()).map_err(|e| bad(e.to_string()))?;
        Ok(Self {
            state: format!("{base}/state"),
            command: format!("{base}/command"),
            telemetry: format!("{base}/telemetry"),
            plant_bridge: format!("{base}/bridge/plant"),
            controller_bridge: format!("{base}/bridge/controller"),
        })
    }
}

/// Checks each endpoint (`tcp/127.0.0.1:7447`, `tcp/[::1]:7447`, `tcp/vehicle.local:7447`).
pub fn parse_endpoints(endpoints: &[String]) -> Result<Vec<String>, BridgeError> {
    endpoints
        .iter()
        .map(|text| {
            let bad = |reason: String| BridgeError::Endpoint {
                endpoint: text.clone(),
                reason,
            };
            let endpoint = EndPoint::from_str(text).map_err(|e| bad(e.to_string()))?;
            let canonical = endpoint.to_string();
            if canonical.contains(['"', '\\']) {
                return Err(bad("quotes and backslashes are not allowed".to_owned()));
            }
            if endpoint.protocol().as_str() != "tcp" {
                return Err(bad(format!(
                    "protocol {:?}: this build speaks tcp only",
                    endpoint.protocol().as_str()
                )));
            }
            Ok(canonical)
        })
        .collect()
}

fn json_list(items: &[String]) -> String {
    let quoted: Vec<String> = items.iter().map(|e| format!("\"{e}\"")).collect();
    format!("[{}]", quoted.join(","))
}

/// Opens the Zenoh peer session on `listen` and `connect` (endpoints checked by
/// [`parse_endpoints`]).
pub fn open_session(listen: &[String], connect: &[String]) -> Result<zenoh::Session, BridgeError> {
    if listen.is_empty() && connect.is_empty() {
        return Err(BridgeError::NoEndpoint);
    }
    let mut config = zenoh::Config::default();
    let settings = [
        ("mode", "\"peer\"".to_owned()),
        ("listen/endpoints", json_list(listen)),
        ("connect/endpoints", json_list(connect)),
        ("scouting/multicast/enabled", "false".to_owned()),
        (
            "connect/retry",
            format!(
                "{{ period_init_ms: {RETRY_INIT_MS}, period_max_ms: {RETRY_MAX_MS}, \
                 period_increase_factor: 2 }}"
            ),
        ),
    ];
    for (key, value) in settings {
        config
            .insert_json5(key, &value)
            .map_err(|e| BridgeError::Zenoh {
                what: "setting the session's config",
                reason: format!("{key} = {value}: {e}"),
            })?;
    }
    zenoh::open(config).wait().map_err(|e| BridgeError::Zenoh {
        what: "opening the session (is a --listen port taken?)",
        reason: e.to_string(),
    })
}

/// A publisher for `key`: latest-value (drop when congested); `urgent` for state and command
/// (real-time priority, sent at once instead of batched).
pub fn publisher(
    session: &zenoh::Session,
    key: &str,
    urgent: bool,
) -> Result<Publisher<'static>, BridgeError> {
    let (priority, express) = if urgent {
        (Priority::RealTime, true)
    } else {
        (Priority::Data, false)
    };
    session
        .declare_publisher(key.to_owned())
        .congestion_control(CongestionControl::Drop)
        .priority(priority)
        .express(express)
        .wait()
        .map_err(|e| BridgeError::Zenoh {
            what: "declaring a publisher",
            reason: format!("{key}: {e}"),
        })
}

/// A subscriber for `key` that keeps the newest `keep` samples.
pub fn subscriber(
    session: &zenoh::Session,
    key: &str,
    keep: usize,
) -> Result<Subscriber<RingChannelHandler<Sample>>, BridgeError> {
    session
        .declare_subscriber(key.to_owned())
        .with(RingChannel::new(keep))
        .wait()
        .map_err(|e| BridgeError::Zenoh {
            what: "declaring a subscriber",
            reason: format!("{key}: {e}"),
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_built_under_auvms_and_the_name() {
        let keys = Keys::new("hil-1/vehicle").unwrap();
        assert_eq!(keys.state, "auvms/hil-1/vehicle/state");
        assert_eq!(keys.command, "auvms/hil-1/vehicle/command");
        assert_eq!(keys.telemetry, "auvms/hil-1/vehicle/telemetry");
        assert_eq!(keys.plant_bridge, "auvms/hil-1/vehicle/bridge/plant");
    }

    #[test]
    fn a_name_with_wildcards_or_empty_chunks_is_refused_by_name() {
        for name in ["", "a/*", "a//b", "a/", "x$y"] {
            let error = Keys::new(name).unwrap_err();
            assert!(error.to_string().contains(&format!("{name:?}")), "{error}");
        }
    }

    #[test]
    fn tcp_endpoints_pass_and_others_are_named() {
        let ok = parse_endpoints(&["tcp/127.0.0.1:7447".to_owned()]).unwrap();
        assert_eq!(ok, ["tcp/127.0.0.1:7447"]);
        for bad in ["127.0.0.1:7447", "udp/127.0.0.1:7447", "tcp/\"x\":1"] {
            let error = parse_endpoints(&[bad.to_owned()]).unwrap_err();
            assert!(error.to_string().contains(&format!("{bad:?}")), "{error}");
        }
    }
}
