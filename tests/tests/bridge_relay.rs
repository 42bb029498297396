//! `auvms-bridge`'s library: two bridges in one process on loopback, standing for the plant's and the controller's
//! hosts (two service prefixes, one deployment name): what crosses, how it is re-stamped, and
//! what is refused.

use std::net::TcpListener;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use auvms_bridge::wire;
use auvms_bridge::{BridgeConfig, BridgeError, Counters, Side, Snapshot};
use auvms_ipc::{ControllerPorts, ObserverPorts, PlantPorts};
use ipc_types::{
    CommandMode, ControlCommand, Header, PlantState, ServiceNames, Telemetry, TickTiming, CHANNELS,
};
use zenoh::Wait;

const RUN_ID: u64 = 77;
const PERIOD_NS: u64 = 1_000_000;
const WITHIN: Duration = Duration::from_secs(10);
const RETRY: Duration = Duration::from_millis(5);

fn free_port() -> u16 {
    let listener = TcpListener::bind("127.0.0.1:0").expect("a free loopback port");
    listener.local_addr().expect("bound").port()
}

struct Bridge {
    counters: Arc<Counters>,
    handle: Option<JoinHandle<Result<Snapshot, BridgeError>>>,
}

/// Two bridges of deployment `name`: the plant side on `{name}-a`, listening, the controller
/// side on `{name}-b`, connecting.
struct Pair {
    name: String,
    endpoint: String,
    stop: Arc<AtomicBool>,
    plant: Bridge,
    controller: Bridge,
}

impl Pair {
    fn start(test: &str) -> Self {
        let name = format!("relay-{test}-{}", std::process::id());
        let endpoint = format!("tcp/127.0.0.1:{}", free_port());
        let stop = Arc::new(AtomicBool::new(false));
        let start = |side: Side, prefix: String, listen: Vec<String>, connect: Vec<String>| {
            let config = BridgeConfig {
                side,
                prefix,
                name: Some(name.clone()),
                listen,
                connect,
                stats_interval: Duration::from_secs(1),
            };
            let counters = Arc::new(Counters::default());
            let watched = Arc::clone(&counters);
            let stop = Arc::clone(&stop);
            let handle =
                std::thread::spawn(move || auvms_bridge::run_counting(&config, &stop, watched));
            Bridge {
                counters,
                handle: Some(handle),
            }
        };
        let plant = start(
            Side::Plant,
            format!("{name}-a"),
            vec![endpoint.clone()],
            vec![],
        );
        let controller = start(
            Side::Controller,
            format!("{name}-b"),
            vec![],
            vec![endpoint.clone()],
        );
        let pair = Self {
            name,
            endpoint,
            stop,
            plant,
            controller,
        };
        let start = Instant::now();
        while !(pair.plant.counters.link_up.load(Ordering::Relaxed)
            && pair.controller.counters.link_up.load(Ordering::Relaxed))
        {
            assert!(start.elapsed() < WITHIN, "the bridges did not link up");
            assert!(
                !pair.plant.handle.as_ref().unwrap().is_finished()
                    && !pair.controller.handle.as_ref().unwrap().is_finished(),
                "a bridge stopped"
            );
            std::thread::sleep(RETRY);
        }
        pair
    }

    fn names(&self, host: &str) -> ServiceNames {
        ServiceNames::new(&format!("{}-{host}", self.name)).unwrap()
    }

    /// Stops both bridges; their final counts (plant side, controller side).
    fn stop(mut self) -> (Snapshot, Snapshot) {
        self.stop.store(true, Ordering::Relaxed);
        let join = |b: &mut Bridge| {
            b.handle
                .take()
                .unwrap()
                .join()
                .expect("the bridge thread does not panic")
                .expect("the bridge ran")
        };
        (join(&mut self.plant), join(&mut self.controller))
    }
}

impl Drop for Pair {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

/// Calls `attempt` until it returns `Some`, for at most [`WITHIN`].
fn eventually<T>(what: &str, mut attempt: impl FnMut() -> Option<T>) -> T {
    let start = Instant::now();
    loop {
        if let Some(value) = attempt() {
            return value;
        }
        assert!(start.elapsed() < WITHIN, "{what} within {WITHIN:?}");
        std::thread::sleep(RETRY);
    }
}

fn now_ns() -> u64 {
    auvms_runtime::clock::monotonic_now_ns()
}

fn numbered(base: f64) -> [f64; CHANNELS] {
    std::array::from_fn(|i| base + i as f64 / 3.0)
}

#[test]
fn a_state_and_its_command_cross_with_the_plants_stamp_put_back() {
    let _machine = auvms_tests::machine_shared();
    let pair = Pair::start("cross");
    let plant = PlantPorts::open(&pair.names("a"), "test-plant").unwrap();
    let controller = ControllerPorts::open(&pair.names("b"), "test-controller").unwrap();
    let recorder = ObserverPorts::open(&pair.names("a"), "test-recorder").unwrap();

    // The state, published until it arrives (the first may go out before the routes are up).
    let mut sent = PlantState::at_rest(RUN_ID, 5, PERIOD_NS, 0);
    sent.q = numbered(1.0);
    sent.qd = numbered(-1.0);
    let received = eventually("the state crosses", || {
        sent.header.publish_time_ns = now_ns();
        plant.publish_state(&sent).unwrap();
        std::thread::sleep(RETRY);
        controller.latest_state().unwrap()
    });
    assert_eq!(received.q.map(f64::to_bits), sent.q.map(f64::to_bits));
    assert_eq!(received.qd.map(f64::to_bits), sent.qd.map(f64::to_bits));
    assert_eq!((received.header.run_id, received.header.seq), (RUN_ID, 5));
    assert!(
        received.header.publish_time_ns >= sent.header.publish_time_ns,
        "re-stamped on arrival"
    );

    // The controller answers with its host's stamp of the state; the plant gets its own back.
    let command = ControlCommand {
        header: Header::new::<ControlCommand>(RUN_ID, 0, now_ns()),
        state_seq: received.header.seq,
        state_publish_time_ns: received.header.publish_time_ns,
        u: numbered(-30.0),
        mode: CommandMode::Normal as u32,
        reserved: 0,
        actuators: ipc_types::ActuatorCommand::default(),
    };
    let answered = eventually("the command crosses", || {
        controller.publish_command(&command).unwrap();
        std::thread::sleep(RETRY);
        plant.latest_command().unwrap()
    });
    assert_eq!(answered.u.map(f64::to_bits), command.u.map(f64::to_bits));
    assert_eq!(answered.state_seq, 5);
    assert_eq!(answered.state_publish_time_ns, sent.header.publish_time_ns);

    // Telemetry reaches the plant host's recorders.
    let telemetry = Telemetry {
        header: Header::new::<Telemetry>(RUN_ID, 0, now_ns()),
        state_seq: 5,
        sim_time_ns: 5 * PERIOD_NS,
        reference_pos: numbered(0.5),
        reference_vel: [0.0; CHANNELS],
        reference_acc: [0.0; CHANNELS],
        q: sent.q,
        qd: sent.qd,
        u: command.u,
        z1: [0.0; CHANNELS],
        z2: [0.0; CHANNELS],
        z3: [0.0; CHANNELS],
        k: [0.0; CHANNELS],
        w_o: [0.0; CHANNELS],
        disturbance_true: [0.0; CHANNELS],
        timing: TickTiming::default(),
        mode: CommandMode::Normal as u32,
        state_flags: 0,
        law: 0,
        law_switches: 0,
        fresh_mask: sent.fresh_mask,
        reserved: 0,
        q_true: sent.q_true,
        qd_true: sent.qd_true,
        thrusts_n: [0.0; ipc_types::MAX_THRUSTERS],
        thruster_count: 0,
        actuator_saturation: 0,
    };
    let mut seen = Vec::new();
    eventually("telemetry crosses", || {
        controller.publish_telemetry(&telemetry).unwrap();
        std::thread::sleep(RETRY);
        recorder.drain_telemetry(|t| seen.push(*t)).unwrap();
        seen.first().copied()
    });
    assert_eq!(seen[0].reference_pos, telemetry.reference_pos);

    let (plant_side, controller_side) = pair.stop();
    assert!(plant_side.state.sent >= 1 && controller_side.state.received >= 1);
    assert!(controller_side.command.sent >= 1 && plant_side.command.received >= 1);
    assert_eq!(
        plant_side.command.refused + controller_side.state.refused,
        0
    );
}

#[test]
fn bytes_of_another_protocol_version_or_length_are_counted_and_dropped() {
    let _machine = auvms_tests::machine_shared();
    let pair = Pair::start("refused");
    let plant = PlantPorts::open(&pair.names("a"), "test-plant").unwrap();

    // A foreign client on the link, speaking protocol version 99.
    let mut config = zenoh::Config::default();
    for (key, value) in [
        ("mode", "\"client\"".to_owned()),
        ("connect/endpoints", format!("[\"{}\"]", pair.endpoint)),
        ("scouting/multicast/enabled", "false".to_owned()),
    ] {
        config.insert_json5(key, &value).unwrap();
    }
    let session = zenoh::open(config).wait().unwrap();
    let key = format!("auvms/{}/command", pair.name);
    let mut foreign = ControlCommand {
        header: Header::new::<ControlCommand>(RUN_ID, 0, 1),
        u: [1.0; CHANNELS],
        ..ControlCommand::default()
    };
    foreign.header.protocol_version = 99;
    let mut bytes = Vec::new();
    wire::encode(&foreign, &mut bytes);

    let counters = &pair.plant.counters.command;
    eventually("both refused", || {
        session.put(key.clone(), bytes.clone()).wait().unwrap();
        session.put(key.clone(), vec![1_u8, 2, 3]).wait().unwrap();
        std::thread::sleep(RETRY);
        let refused = counters.refused.load(Ordering::Relaxed);
        (refused >= 2).then_some(())
    });
    assert_eq!(counters.received.load(Ordering::Relaxed), 0);
    assert_eq!(
        plant.latest_command().unwrap(),
        None,
        "nothing reached the plant"
    );
    session.close().wait().unwrap();
    let (plant_side, _) = pair.stop();
    assert!(plant_side.command.refused >= 2);
}
