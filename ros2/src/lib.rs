//! `auvms-ros2`: a deployment seen from ROS 2, without ROS 2 installed.
//!
//! rmw_zenoh, ROS 2's Zenoh middleware, maps every topic onto a Zenoh key expression, announces
//! nodes and publishers with liveliness tokens and attaches a small record to every sample. A
//! process that writes those keys, tokens and attachments with the `zenoh` crate is a ROS 2 node
//! to `ros2 topic echo`, rviz, Foxglove and any rmw_zenoh node. The wire targets rmw_zenoh
//! **0.2.5** (ROS 2 Jazzy; `ros2/rmw_zenoh`, `liveliness_utils.cpp` and
//! `attachment_helpers.cpp` of the 0.2.x line).
//!
//! * [`names`]: data keys, liveliness tokens, the QoS field, ROS 2 name rules.
//! * [`attachment`]: the 33-byte record on every sample.
//! * [`msgs`]: the messages as serde types, their RIHS01 type hashes, the CDR payload.
//! * [`frames`]: NED / FRD to ENU / FLU (REP 103, REP 105).
//! * [`node`]: a node on a Zenoh session, its publishers and their tokens.
//! * [`topics`]: the messages built from the controller's telemetry.
//! * [`reference`]: the hull and arm references it subscribes to (`--references`), checked,
//!   converted to NED / FRD and handed to the controller over iceoryx2.
//! * [`hil`]: the topics between a ROS 2 plant and its robot, and their conversions.
//! * [`plant`]: a ROS 2 robot behind the `Plant` seam (`auvms-ros2 plant`), HIL over ROS 2.
//! * [`robot`]: a plant (the simulator) served as a ROS 2 robot (`auvms-ros2 robot`).
//! * [`slot`]: the latest-value slots between the real-time thread and Zenoh's.
//!
//! The node reads the deployment's telemetry over iceoryx2 (a [`TelemetryObserver`]: no slot on
//! the state and command services) and publishes at a configurable rate decimated from the 1 kHz loop; it is never on the
//! loop's path: a slow or absent ROS 2 side costs the controller nothing.

pub mod attachment;
pub mod frames;
pub mod hil;
pub mod msgs;
pub mod names;
pub mod node;
pub mod plant;
pub mod reference;
pub mod robot;
pub mod slot;
pub mod topics;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use auvms_ipc::TelemetryObserver;
use ipc_types::{ServiceNames, Telemetry};

use crate::node::{Node, TopicPublisher, TopicSubscriber};
use crate::reference::ReferenceForwarder;
use crate::topics::SafeEntries;

/// Why the node could not start or had to stop.
#[derive(Debug, thiserror::Error)]
pub enum Ros2Error {
    #[error("{what} {name:?}: {reason}")]
    Name {
        what: &'static str,
        name: String,
        reason: String,
    },
    #[error("ROS domain id {0}: expected 0 to {max}", max = names::MAX_DOMAIN_ID)]
    DomainId(u32),
    #[error("publish rate {0} Hz: expected (0, 1000]")]
    Rate(f64),
    #[error("CDR: {0}")]
    Cdr(String),
    #[error("Zenoh: {what}: {reason}")]
    Zenoh { what: &'static str, reason: String },
    #[error(transparent)]
    Link(#[from] auvms_bridge::BridgeError),
    #[error("service prefix: {0}")]
    Prefix(#[from] ipc_types::ServiceNameError),
    #[error(transparent)]
    Ipc(#[from] auvms_ipc::IpcError),
}

/// `p50 / p99 / p99.9 / max us (n samples)` of a histogram of microseconds.
pub fn percentiles_us(h: &hdrhistogram::Histogram<u64>) -> String {
    if h.is_empty() {
        return "no samples".to_owned();
    }
    format!(
        "p50 {} / p99 {} / p99.9 {} / max {} us ({} samples)",
        h.value_at_quantile(0.5),
        h.value_at_quantile(0.99),
        h.value_at_quantile(0.999),
        h.max(),
        h.len()
    )
}

/// The highest publish rate: the loop's own.
pub const MAX_RATE_HZ: f64 = 1000.0;
/// How often telemetry is read, at most (the ring holds seconds of it).
const POLL: Duration = Duration::from_millis(2);

/// What the node publishes, and where.
#[derive(Debug, Clone, PartialEq)]
pub struct Ros2Config {
    /// The iceoryx2 service prefix of the deployment on this host.
    pub prefix: String,
    pub node: names::NodeName,
    /// Zenoh endpoints to listen on and to connect to (a router: `tcp/127.0.0.1:7447`).
    pub listen: Vec<String>,
    pub connect: Vec<String>,
    /// Messages per topic per second, at most.
    pub rate_hz: f64,
    /// Subscribe to `hull_reference` and `arm_reference` and forward them to the controller.
    pub references: bool,
}

/// What one run of the node did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counts {
    /// Telemetry samples read.
    pub telemetry: u64,
    /// Rounds published (each one message per topic).
    pub published: u64,
    /// Wrenches left out at the Euler singularity.
    pub wrench_skipped: u64,
    /// Messages Zenoh refused.
    pub failures: u64,
    /// References forwarded and dropped (`--references`).
    pub references: reference::ReferenceCounts,
}

/// The node's four publishers.
struct Topics {
    joint_states: TopicPublisher,
    odom: TopicPublisher,
    wrench: TopicPublisher,
    status: TopicPublisher,
}

impl Topics {
    fn declare(node: &mut Node) -> Result<Self, Ros2Error> {
        Ok(Self {
            joint_states: node.publisher("joint_states", msgs::JOINT_STATE)?,
            odom: node.publisher("odom", msgs::ODOMETRY)?,
            wrench: node.publisher("wrench", msgs::WRENCH_STAMPED)?,
            status: node.publisher("status", msgs::DIAGNOSTIC_ARRAY)?,
        })
    }

    fn publish(
        &mut self,
        t: &Telemetry,
        safe: &SafeEntries,
        hardware_id: &str,
        counts: &mut Counts,
    ) {
        let stamp = msgs::Time::from_ns(node::unix_now_ns());
        let results = [
            self.joint_states.put(&topics::joint_states(t, stamp)),
            self.odom.put(&topics::odometry(t, stamp)),
            match topics::wrench(t, stamp) {
                Some(w) => self.wrench.put(&w),
                None => {
                    counts.wrench_skipped += 1;
                    Ok(())
                }
            },
            self.status
                .put(&topics::status(t, safe, stamp, hardware_id)),
        ];
        counts.published += 1;
        counts.failures += results.iter().filter(|r| r.is_err()).count() as u64;
    }
}

/// The reference subscribers and where their samples go.
struct References {
    hull: TopicSubscriber,
    arm: TopicSubscriber,
    forwarder: ReferenceForwarder,
}

impl References {
    fn declare(node: &mut Node, names: &ServiceNames) -> Result<Self, Ros2Error> {
        let publisher = auvms_ipc::ReferencePublisher::open(names, "auvms-ros2-reference")?;
        Ok(Self {
            hull: node.subscriber(reference::HULL_TOPIC, msgs::POSE_STAMPED)?,
            arm: node.subscriber(reference::ARM_TOPIC, msgs::JOINT_STATE)?,
            forwarder: ReferenceForwarder::new(publisher),
        })
    }

    /// Takes every sample waiting, oldest first.
    fn poll(&mut self) {
        fn attachment(sample: &zenoh::sample::Sample) -> Option<Vec<u8>> {
            sample.attachment().map(|a| a.to_bytes().into_owned())
        }
        while let Some(sample) = self.hull.try_next() {
            let payload = sample.payload().to_bytes();
            let decoded = reference::hull_reference(&payload, attachment(&sample).as_deref());
            self.forwarder.take_hull(decoded);
        }
        while let Some(sample) = self.arm.try_next() {
            let payload = sample.payload().to_bytes();
            let decoded = reference::arm_reference(&payload, attachment(&sample).as_deref());
            self.forwarder.take_arm(decoded);
        }
    }
}

/// Runs the node until `stop` is set; returns what it did.
pub fn run(config: &Ros2Config, stop: &AtomicBool) -> Result<Counts, Ros2Error> {
    if !(config.rate_hz > 0.0 && config.rate_hz <= MAX_RATE_HZ) {
        return Err(Ros2Error::Rate(config.rate_hz));
    }
    let names = ServiceNames::new(&config.prefix)?;
    let listen = auvms_bridge::link::parse_endpoints(&config.listen)?;
    let connect = auvms_bridge::link::parse_endpoints(&config.connect)?;
    let ports = TelemetryObserver::open(&names, "auvms-ros2")?;
    let session = auvms_bridge::link::open_session(&listen, &connect)?;
    let mut node = Node::new(session, config.node.clone())?;
    let mut topics = Topics::declare(&mut node)?;
    let mut references = if config.references {
        let references = References::declare(&mut node, &names)?;
        tracing::info!(
            "forwarding references from {} (geometry_msgs/PoseStamped in {}) and {} \
             (sensor_msgs/JointState) to {}",
            references.hull.topic,
            frames::ODOM_FRAME,
            references.arm.topic,
            names.controller_reference()
        );
        Some(references)
    } else {
        None
    };
    let hardware_id = format!("auvms/{}", names.prefix());
    tracing::info!(
        "ROS 2 node {}/{} (domain {}) publishing {}, {}, {}, {} at {} Hz from {}: listen \
         {listen:?}, connect {connect:?}",
        config.node.namespace.trim_end_matches('/'),
        config.node.name,
        config.node.domain_id,
        topics.joint_states.topic,
        topics.odom.topic,
        topics.wrench.topic,
        topics.status.topic,
        config.rate_hz,
        names.prefix()
    );

    let period = Duration::from_secs_f64(1.0 / config.rate_hz);
    let mut counts = Counts::default();
    let mut safe = SafeEntries::default();
    let mut newest: Option<Telemetry> = None;
    let mut last_publish: Option<Instant> = None;
    while !stop.load(Ordering::Relaxed) {
        let _ = ports.drain_telemetry(|t| {
            safe.note(t);
            newest = Some(*t);
            counts.telemetry += 1;
        });
        if let Some(references) = &mut references {
            references.poll();
        }
        let due = last_publish.is_none_or(|at| at.elapsed() >= period);
        if let (true, Some(t)) = (due, newest.take()) {
            topics.publish(&t, &safe, &hardware_id, &mut counts);
            last_publish = Some(Instant::now());
        }
        std::thread::sleep(POLL.min(period));
    }
    tracing::info!(
        "stopped: {} telemetry samples read, {} rounds published, {} wrenches skipped at the \
         Euler singularity, {} publish failures",
        counts.telemetry,
        counts.published,
        counts.wrench_skipped,
        counts.failures
    );
    if let Some(r) = &references {
        counts.references = r.forwarder.counts;
        tracing::info!(
            "references: {} forwarded to the controller, {} samples dropped",
            r.forwarder.counts.forwarded,
            r.forwarder.counts.dropped
        );
    }
    drop(references);
    drop(topics);
    node.close();
    Ok(counts)
}
