//! `auvms-bridge`: one deployment's plant and controller on two hosts.
//!
//! iceoryx2 is shared memory on one host. For hardware-in-the-loop staging the controller runs
//! on the vehicle's computer and the plant (the simulator, or the test rig's hardware bridge)
//! on another machine; a bridge on each host relays the deployment's messages over Zenoh:
//!
//! ```text
//!  host A (plant)                                          host B (controller)
//!  auvms-plant --iceoryx2-- auvms-bridge --Zenoh/TCP-- auvms-bridge --iceoryx2-- auvms-controller
//!                           --side plant    state ->     --side controller
//!                                        <- command
//!                                        <- telemetry
//! ```
//!
//! Neither the plant nor the controller knows: toward iceoryx2 the bridge on the plant's host
//! is the controller (it reads states, publishes commands and telemetry) and the bridge on the
//! controller's host is the plant (it publishes states, reads commands and telemetry), with the
//! ports of [`auvms_ipc::bridge`]. A lost link, or a lost bridge, is silence on the far side,
//! and silence is what the existing fail-safes act on: the controller goes DEGRADED after
//! `stale_after_ticks` ticks without a state, then SAFE, the plant ramps its last command out once it is
//! older than `hold_last_ms`.
//!
//! * [`wire`]: the bytes of a message on the link (its `ipc-types` layout, little-endian),
//!   checked on receipt.
//! * [`link`]: the Zenoh session, the key expressions `auvms/{name}/state|command|telemetry`,
//!   and their latest-value QoS.
//! * [`relay`]: the two threads of a bridge, one per direction.
//! * [`counters`]: what is relayed, refused and lost, and the link's state.
//!
//! **Timestamps.** `CLOCK_MONOTONIC` of two hosts shares no epoch, and every process compares
//! a message's `header.publish_time_ns` with its own clock (the controller aligns its ticks to
//! the plant's states and measures their age; the plant times out old commands). So a bridge
//! re-stamps `header.publish_time_ns` with its own clock when it publishes a message on its
//! host: the time it was published *there*. The one time a peer echoes back,
//! `ControlCommand::state_publish_time_ns`, is put back to the plant's own stamp of that state
//! by the plant's bridge. Round trips (measured at the plant, one clock) therefore include
//! the link both ways; state and command ages are those on the receiving host. On the link
//! itself every message carries its sender's stamps unchanged.
//!
//! The bridge is not a real-time loop: Zenoh allocates per sample (its buffers, its tokio
//! tasks). The relay threads keep their own part allocation-free (one encode buffer per thread,
//! reused; counters are atomics; logging happens on the main thread).

pub mod counters;
pub mod link;
pub mod relay;
pub mod wire;

use std::fmt;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use zenoh::sample::SampleKind;
use zenoh::Wait;

pub use counters::{Counters, Snapshot};
use link::Keys;

/// Which process lives on this bridge's host.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// The plant is here: the bridge reads states and publishes commands and telemetry.
    Plant,
    /// The controller is here: the bridge publishes states and reads commands and telemetry.
    Controller,
}

impl fmt::Display for Side {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Plant => "plant",
            Self::Controller => "controller",
        })
    }
}

/// What one bridge relays, and where.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BridgeConfig {
    pub side: Side,
    /// The iceoryx2 service prefix of the deployment on this host.
    pub prefix: String,
    /// The deployment's name on the link (`auvms/{name}/...`); the prefix when `None`. Both
    /// bridges of a deployment must use the same name.
    pub name: Option<String>,
    /// Zenoh endpoints to listen on (`tcp/0.0.0.0:7447`).
    pub listen: Vec<String>,
    /// Zenoh endpoints to connect to (`tcp/vehicle.local:7447`), retried while unreachable.
    pub connect: Vec<String>,
    /// How often the counters are logged when they changed.
    pub stats_interval: Duration,
}

/// Why the bridge could not start or had to stop.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    #[error("service prefix: {0}")]
    Prefix(#[from] ipc_types::ServiceNameError),
    #[error("deployment name {name:?} does not make a Zenoh key auvms/{name}/...: {reason}")]
    Key { name: String, reason: String },
    #[error("endpoint {endpoint:?}: {reason} (expected e.g. tcp/127.0.0.1:7447)")]
    Endpoint { endpoint: String, reason: String },
    #[error("no endpoint: give --listen, --connect or both")]
    NoEndpoint,
    #[error("Zenoh: {what}: {reason}")]
    Zenoh { what: &'static str, reason: String },
    #[error(transparent)]
    Ipc(#[from] auvms_ipc::IpcError),
    #[error("cannot start the {thread} thread: {source}")]
    Thread {
        thread: &'static str,
        source: std::io::Error,
    },
    #[error("the {0} thread panicked")]
    Panicked(&'static str),
}

/// How often the main thread looks at the stop flag, the relay threads and the counters.
const SUPERVISE_EVERY: Duration = Duration::from_millis(100);

/// Runs the bridge until `stop` is set (or a relay thread fails). Returns the final counts.
pub fn run(config: &BridgeConfig, stop: &AtomicBool) -> Result<Snapshot, BridgeError> {
    run_counting(config, stop, Arc::new(Counters::default()))
}

/// [`run`], counting into `counters`, which the caller can watch while it runs.
pub fn run_counting(
    config: &BridgeConfig,
    stop: &AtomicBool,
    counters: Arc<Counters>,
) -> Result<Snapshot, BridgeError> {
    let names = ipc_types::ServiceNames::new(&config.prefix)?;
    let name = config.name.as_deref().unwrap_or(&config.prefix);
    let keys = Keys::new(name)?;
    let listen = link::parse_endpoints(&config.listen)?;
    let connect = link::parse_endpoints(&config.connect)?;
    let session = link::open_session(&listen, &connect)?;

    // The streams first, the liveliness token last: the other bridge sees this one come up
    // only once everything it will send to is declared.
    let streams = relay::Streams::declare(&session, &keys, config.side)?;
    let _liveliness = watch_link(&session, &keys, config.side, &counters)?;
    tracing::info!(
        "bridging {} ({} host) as auvms/{name}: listen {listen:?}, connect {connect:?}",
        names.prefix(),
        config.side
    );

    let result = relay_until_stopped(config, stop, &names, &streams, &counters);
    log_first_refusals(&counters);
    let last = counters.snapshot();
    tracing::info!("stopped: {last}");
    drop(streams);
    let _ = session.close().wait();
    result.map(|()| last)
}

/// This bridge's liveliness token, and the watch on the other one's that keeps `link_up` and
/// `link_losses`; both live as long as the returned pair.
fn watch_link(
    session: &zenoh::Session,
    keys: &Keys,
    side: Side,
    counters: &Arc<Counters>,
) -> Result<
    (
        zenoh::liveliness::LivelinessToken,
        zenoh::pubsub::Subscriber<()>,
    ),
    BridgeError,
> {
    let (own, other, other_side) = match side {
        Side::Plant => (
            &keys.plant_bridge,
            &keys.controller_bridge,
            Side::Controller,
        ),
        Side::Controller => (&keys.controller_bridge, &keys.plant_bridge, Side::Plant),
    };
    let token = session
        .liveliness()
        .declare_token(own.clone())
        .wait()
        .map_err(|e| BridgeError::Zenoh {
            what: "declaring the liveliness token",
            reason: format!("{own}: {e}"),
        })?;
    let watched = Arc::clone(counters);
    let watch = session
        .liveliness()
        .declare_subscriber(other.clone())
        .history(true)
        .callback(move |sample| match sample.kind() {
            SampleKind::Put => {
                watched.link_up.store(true, Ordering::Relaxed);
                tracing::info!("link up: the {other_side} host's bridge is reachable");
            }
            SampleKind::Delete => {
                watched.link_up.store(false, Ordering::Relaxed);
                watched.link_losses.fetch_add(1, Ordering::Relaxed);
                tracing::warn!(
                    "link lost: the {other_side} host's bridge is out of reach; nothing is \
                     relayed until it is back (the controller goes SAFE on stale states, the \
                     plant applies zero force on stale commands)"
                );
            }
        })
        .wait()
        .map_err(|e| BridgeError::Zenoh {
            what: "watching the other bridge's liveliness",
            reason: format!("{other}: {e}"),
        })?;
    Ok((token, watch))
}

/// The two relay threads, one per direction, supervised from this one: until `stop` is set
/// or a thread ends, logging the first refusals and the counters every `stats_interval`.
fn relay_until_stopped(
    config: &BridgeConfig,
    stop: &AtomicBool,
    names: &ipc_types::ServiceNames,
    streams: &relay::Streams,
    counters: &Counters,
) -> Result<(), BridgeError> {
    let halt = AtomicBool::new(false);
    let state_times = relay::StateTimes::new();
    let relay = relay::Relay {
        names,
        streams,
        counters,
        state_times: &state_times,
        halt: &halt,
    };
    std::thread::scope(|scope| {
        let spawn = |thread: &'static str, body: fn(&relay::Relay) -> Result<(), BridgeError>| {
            let relay = &relay;
            std::thread::Builder::new()
                .name(format!("bridge-{thread}"))
                .spawn_scoped(scope, move || body(relay))
                .map_err(|source| BridgeError::Thread { thread, source })
        };
        let (up, down) = match config.side {
            Side::Plant => ("state", "command"),
            Side::Controller => ("command", "state"),
        };
        let uplink = spawn(up, relay::uplink)?;
        let downlink = match spawn(down, relay::downlink) {
            Ok(handle) => handle,
            Err(e) => {
                halt.store(true, Ordering::Relaxed);
                let _ = uplink.join();
                return Err(e);
            }
        };

        let mut logged = Snapshot::default();
        let mut last_log = Instant::now();
        while !halt.load(Ordering::Relaxed) {
            std::thread::sleep(SUPERVISE_EVERY);
            if stop.load(Ordering::Relaxed) || uplink.is_finished() || downlink.is_finished() {
                halt.store(true, Ordering::Relaxed);
            }
            log_first_refusals(counters);
            if last_log.elapsed() >= config.stats_interval {
                let now = counters.snapshot();
                if now != logged {
                    tracing::info!("{now}");
                    logged = now;
                }
                last_log = Instant::now();
            }
        }
        let up_result = uplink.join().map_err(|_| BridgeError::Panicked(up))?;
        let down_result = downlink.join().map_err(|_| BridgeError::Panicked(down))?;
        up_result.and(down_result)
    })
}

fn log_first_refusals(counters: &Counters) {
    for stream in [&counters.state, &counters.command, &counters.telemetry] {
        if let Some(error) = stream.take_first_refusal_to_log() {
            tracing::warn!(
                "refusing messages from the link: {error} (counted and dropped; later ones \
                 only counted)"
            );
        }
    }
}
