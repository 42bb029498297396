//! The plant and the controller on "two hosts": two service prefixes on this machine, each with
//! its own `auvms-bridge`, linked over Zenoh on loopback. Neither binary knows: lockstep
//! across the bridges is bit-identical to the in-process run, a realtime run completes and
//! reports its round trip, a killed bridge sends the controller SAFE within its stale threshold
//! (and the plant to zero force) and the run recovers when the bridge is back, and a Zenoh
//! client written from the documented layout alone decodes the states on the link.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use auvms_control::config::ControllerConfig;
use auvms_ipc::PlantPorts;
use auvms_tests::{
    binary, free_port, python_peers_available, read_timing_json, run_python_peer, unique_prefix,
    ChildGuard, PeerWatcher, ScratchDir, TelemetryRecorder,
};
use ipc_types::{
    CommandMode, PlantState, ServiceNames, StateFlags, Telemetry, CHANNELS, PROTOCOL_VERSION,
};

const TASK1_TICKS: usize = 15_001;
/// The controller's default `thresholds.stale_after_ticks` plus `failsafe.degraded_max_ms` at
/// 1 kHz: the ticks from the last fresh state to the first SAFE one.
const STALE_AFTER_TICKS: u64 = 3 + 100;
/// The controller's default `failsafe.safe_ramp_ms` at 1 kHz.
const SAFE_RAMP_TICKS: usize = 100;
const PERIOD_NS: u64 = 1_000_000;
const STARTUP: Duration = Duration::from_secs(20);
/// How long relayed telemetry may trail the original.
const RELAY_GRACE: Duration = Duration::from_secs(5);
/// Slack on top of the stale threshold for the wall-clock check: the kill itself, and the
/// scheduling delays of a shared 2-core machine.
const SAFE_SLACK_NS: u64 = 100_000_000;

/// One deployment on two "hosts": prefix `{name}-a` for the plant, `{name}-b` for the
/// controller, one deployment name on the link, a loopback port of its own.
struct TwoHosts {
    dir: ScratchDir,
    name: String,
    plant_prefix: String,
    controller_prefix: String,
    endpoint: String,
}

impl TwoHosts {
    fn new(test: &str) -> Self {
        let name = unique_prefix(test);
        Self {
            dir: ScratchDir::new(test),
            plant_prefix: format!("{name}-a"),
            controller_prefix: format!("{name}-b"),
            endpoint: format!("tcp/127.0.0.1:{}", free_port()),
            name,
        }
    }

    fn log(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    /// The plant's host's bridge, listening.
    fn plant_bridge(&self, log: &str) -> ChildGuard {
        ChildGuard::spawn(
            &binary("auvms-bridge"),
            &[
                "--side",
                "plant",
                "--prefix",
                &self.plant_prefix,
                "--name",
                &self.name,
                "--listen",
                &self.endpoint,
                "--stats-interval-s",
                "1",
            ],
            &self.log(log),
        )
    }

    /// The controller's host's bridge, connecting.
    fn controller_bridge(&self, log: &str) -> ChildGuard {
        ChildGuard::spawn(
            &binary("auvms-bridge"),
            &[
                "--side",
                "controller",
                "--prefix",
                &self.controller_prefix,
                "--name",
                &self.name,
                "--connect",
                &self.endpoint,
                "--stats-interval-s",
                "1",
            ],
            &self.log(log),
        )
    }

    /// Both bridges, linked.
    fn bridges(&self) -> (ChildGuard, ChildGuard) {
        let mut plant_side = self.plant_bridge("bridge-a.log");
        let mut controller_side = self.controller_bridge("bridge-b.log");
        plant_side.wait_for_log("link up", STARTUP);
        controller_side.wait_for_log("link up", STARTUP);
        (plant_side, controller_side)
    }

    fn controller(&self, args: &[&str]) -> ChildGuard {
        let out = self.dir.path().join("timing");
        let mut all = vec![
            "--prefix",
            &self.controller_prefix,
            "--output-dir",
            out.to_str().unwrap(),
        ];
        all.extend_from_slice(args);
        ChildGuard::spawn(
            &binary("auvms-controller"),
            &all,
            &self.log("controller.log"),
        )
    }

    fn plant(&self, args: &[&str]) -> ChildGuard {
        let mut all = vec!["serve", "--prefix", &self.plant_prefix];
        all.extend_from_slice(args);
        ChildGuard::spawn(&binary("auvms-plant"), &all, &self.log("plant.log"))
    }
}

/// SIGTERM, then the exit code: a bridge stops cleanly and logs its counts.
fn stop_bridge(bridge: &mut ChildGuard) -> String {
    bridge.signal(libc::SIGTERM);
    let status = bridge.wait_exit(Duration::from_secs(10));
    assert!(status.success(), "{}", bridge.stderr());
    bridge.stderr()
}

fn is_safe(t: &Telemetry) -> bool {
    t.mode == CommandMode::Safe as u32
}

#[test]
fn lockstep_task1_across_two_bridges_is_bit_identical_to_the_in_process_run() {
    let _machine = auvms_tests::machine_shared();
    let hosts = TwoHosts::new("bridge-lockstep");
    let mut on_controller_host = TelemetryRecorder::new(&hosts.controller_prefix);
    let mut on_plant_host = TelemetryRecorder::new(&hosts.plant_prefix);
    let (mut bridge_a, mut bridge_b) = hosts.bridges();

    let mut controller = hosts.controller(&["--mode", "lockstep", "--runs", "1"]);
    controller.wait_for_log("serving lockstep", STARTUP);
    let mut plant = hosts.plant(&["--mode", "lockstep", "--scenario", "task1"]);
    let start = Instant::now();
    // Once the controller's host has every tick, the relayed copy gets a few seconds more.
    let mut all_ticks_at: Option<Instant> = None;
    while start.elapsed() < Duration::from_secs(300) {
        on_controller_host.drain();
        on_plant_host.drain();
        if on_controller_host.samples.len() >= TASK1_TICKS {
            let since = *all_ticks_at.get_or_insert_with(Instant::now);
            if on_plant_host.samples.len() >= TASK1_TICKS || since.elapsed() > RELAY_GRACE {
                break;
            }
        }
        std::thread::sleep(Duration::from_micros(200));
    }
    assert!(
        plant.wait_exit(Duration::from_secs(30)).success(),
        "{}",
        plant.stderr()
    );
    assert!(
        controller.wait_exit(Duration::from_secs(10)).success(),
        "{}",
        controller.stderr()
    );
    eprintln!(
        "lockstep across the bridges: {TASK1_TICKS} ticks in {:.1} s",
        start.elapsed().as_secs_f64()
    );

    let scenario = auvms_scenario::load_scenario("task1").unwrap();
    let expected = auvms_inprocess::run(
        &plant_sim::default_model(),
        &scenario,
        &ControllerConfig::default(),
    )
    .unwrap();
    let across = &on_controller_host.samples;
    assert_eq!(across.len(), TASK1_TICKS, "telemetry of every tick");
    assert_eq!(expected.len(), TASK1_TICKS);
    let bits = |v: &[f64; 9]| v.map(f64::to_bits);
    for (k, (bridged, local)) in across.iter().zip(&expected).enumerate() {
        assert_eq!(
            bridged.state_seq, k as u64,
            "tick {k} answered another state"
        );
        assert_eq!(bits(&bridged.q), bits(&local.q), "q differs at tick {k}");
        assert_eq!(bits(&bridged.qd), bits(&local.qd), "q' differs at tick {k}");
        assert_eq!(bits(&bridged.u), bits(&local.u), "u differs at tick {k}");
    }

    // The plant's host saw the same telemetry, relayed: only the publish stamp differs.
    assert_eq!(
        on_plant_host.samples.len(),
        TASK1_TICKS,
        "relayed telemetry; the bridges:\n{}\n{}",
        bridge_a.stderr(),
        bridge_b.stderr()
    );
    for (relayed, original) in on_plant_host.samples.iter().zip(across) {
        let mut restamped = *relayed;
        restamped.header.publish_time_ns = original.header.publish_time_ns;
        assert_eq!(restamped, *original, "tick {}", original.header.seq);
    }
    let a = stop_bridge(&mut bridge_a);
    let b = stop_bridge(&mut bridge_b);
    assert!(a.contains("stopped:") && !a.contains("refused"), "{a}");
    assert!(b.contains("stopped:") && !b.contains("refused"), "{b}");
}

#[test]
fn a_realtime_run_across_two_bridges_completes_and_reports_its_round_trip() {
    let _machine = auvms_tests::machine_alone();
    const RUN_ID: u64 = 7007;
    const TICKS: u64 = 3_000;
    let hosts = TwoHosts::new("bridge-realtime");
    let (mut bridge_a, mut bridge_b) = hosts.bridges();
    let mut controller = hosts.controller(&["--runs", "1"]);
    controller.wait_for_log("serving realtime", STARTUP);
    let mut plant = hosts.plant(&["--duration-s", "3", "--run-id", &RUN_ID.to_string()]);
    assert!(
        plant.wait_exit(Duration::from_secs(60)).success(),
        "{}",
        plant.stderr()
    );
    assert!(
        controller.wait_exit(Duration::from_secs(20)).success(),
        "{}",
        controller.stderr()
    );
    assert!(
        controller.stderr().contains("Completed"),
        "the run ended at RUN_END:\n{}",
        controller.stderr()
    );

    let timing = read_timing_json(&hosts.dir.path().join(format!("timing/run-{RUN_ID}")));
    let round_trip = &timing["histograms"]["round_trip_ns"];
    let count = round_trip["count"].as_u64().unwrap();
    let p50 = round_trip["p50"].as_u64().unwrap();
    let p99 = round_trip["p99"].as_u64().unwrap();
    eprintln!(
        "realtime across the bridges: {count} round trips, p50 {:.1} us, p99 {:.1} us, \
         {} stale ticks",
        p50 as f64 / 1e3,
        p99 as f64 / 1e3,
        timing["stale_ticks"]
    );
    // Most ticks are answered in time even on a loaded 2-core machine; every answer's round
    // trip spans the link twice.
    assert!(count >= TICKS / 2, "{count} round trips in {TICKS} ticks");
    assert!(p50 > 0 && p50 <= p99);
    let a = stop_bridge(&mut bridge_a);
    let b = stop_bridge(&mut bridge_b);
    assert!(a.contains("stopped:"), "{a}");
    assert!(b.contains("stopped:"), "{b}");
}

#[test]
fn a_killed_bridge_sends_the_controller_safe_within_its_stale_threshold_and_the_run_recovers() {
    let _machine = auvms_tests::machine_alone();
    const RUN_ID: u64 = 8008;
    const SERVED_TICKS: usize = 500;
    let hosts = TwoHosts::new("bridge-kill");
    // A run survives the outage: the controller waits longer than the bridge's restart for
    // the plant's states to come back.
    let config = hosts.dir.path().join("controller.toml");
    std::fs::write(&config, "[thresholds]\nplant_silent_ms = 30000\n").unwrap();
    let mut recorder = TelemetryRecorder::new(&hosts.controller_prefix);
    let plant_host = PeerWatcher::new(&hosts.plant_prefix);
    let (mut bridge_a, mut bridge_b) = hosts.bridges();
    let mut controller = hosts.controller(&["--config", config.to_str().unwrap(), "--runs", "1"]);
    controller.wait_for_log("serving realtime", STARTUP);
    let mut plant = hosts.plant(&["--duration-s", "20", "--run-id", &RUN_ID.to_string()]);

    // Served...
    recorder.record_until(STARTUP, |s| {
        s.iter()
            .filter(|t| t.header.run_id == RUN_ID && !is_safe(t))
            .count()
            >= SERVED_TICKS
    });
    assert!(
        recorder.samples.len() >= SERVED_TICKS,
        "the run is served:\n{}",
        controller.stderr()
    );

    // ...until the controller's host loses its bridge.
    let killed_ns = auvms_runtime::clock::monotonic_now_ns();
    bridge_b.kill_hard();
    let before = recorder.samples.len();
    recorder.record_until(Duration::from_secs(5), |s| s[before..].iter().any(is_safe));
    let samples = &recorder.samples;
    let first_safe = before
        + samples[before..]
            .iter()
            .position(is_safe)
            .expect("the controller went SAFE");
    // The last tick with a new state before SAFE.
    let last_fresh = (1..first_safe)
        .rev()
        .find(|&i| samples[i].state_seq != samples[i - 1].state_seq)
        .expect("fresh states before the loss");
    // DEGRADED for degraded_max_ms of time first: as many ticks, fewer when the loop was late.
    let ticks_to_safe = samples[first_safe].header.seq - samples[last_fresh].header.seq;
    assert!(
        ticks_to_safe <= STALE_AFTER_TICKS + 1 && ticks_to_safe > 3,
        "SAFE at the {ticks_to_safe}th tick without a state"
    );
    assert_eq!(
        samples[last_fresh + 3].mode,
        CommandMode::Degraded as u32,
        "DEGRADED at the 3rd tick without a state"
    );
    let safe_after_ns = samples[first_safe]
        .header
        .publish_time_ns
        .saturating_sub(killed_ns);
    assert!(
        safe_after_ns <= STALE_AFTER_TICKS * PERIOD_NS + SAFE_SLACK_NS,
        "SAFE {safe_after_ns} ns after the kill"
    );
    // After the ramp, SAFE holds its safe command.
    let after_ramp = &samples[(first_safe + SAFE_RAMP_TICKS).min(samples.len())..];
    assert!(
        after_ramp
            .windows(2)
            .all(|w| w[0].u == w[1].u && is_safe(&w[1])),
        "the safe command held after the ramp"
    );
    let last_state_before = samples[last_fresh].state_seq;

    // On the plant's host, the plant applies zero force once its last command timed out.
    let start = Instant::now();
    let zero_force = loop {
        match plant_host.state() {
            // The held command ramps out after hold_last_ms: wait for its end.
            Some(s)
                if StateFlags(s.flags).contains(StateFlags::COMMAND_TIMEOUT)
                    && s.u_applied == [0.0; CHANNELS] =>
            {
                break s
            }
            _ if start.elapsed() > Duration::from_secs(5) => panic!("no command timeout"),
            _ => std::thread::sleep(Duration::from_millis(1)),
        }
    };
    assert_eq!(
        zero_force.u_applied, [0.0; CHANNELS],
        "zero force at the plant"
    );

    // The bridge comes back: fresh states again, NORMAL to the end of the run.
    let mut bridge_b = hosts.controller_bridge("bridge-b-again.log");
    bridge_b.wait_for_log("link up", STARTUP);
    let outage = recorder.samples.len();
    recorder.record_until(Duration::from_secs(10), |s| {
        s[outage..].iter().any(|t| !is_safe(t))
    });
    let recovered = recorder.samples[outage..]
        .iter()
        .find(|t| !is_safe(t))
        .copied()
        .expect("NORMAL again after the bridge is back");
    assert!(recovered.state_seq > last_state_before);

    assert!(
        plant.wait_exit(Duration::from_secs(60)).success(),
        "{}",
        plant.stderr()
    );
    assert!(
        controller.wait_exit(Duration::from_secs(20)).success(),
        "{}",
        controller.stderr()
    );
    assert!(
        controller.stderr().contains("Completed"),
        "the run completed:\n{}",
        controller.stderr()
    );
    let a = stop_bridge(&mut bridge_a);
    assert!(
        a.contains("link lost"),
        "the plant's bridge saw the loss:\n{a}"
    );
    stop_bridge(&mut bridge_b);
}

#[test]
fn a_python_zenoh_client_decodes_the_state_layout_on_the_link() {
    let _machine = auvms_tests::machine_shared();
    const RUN_ID: u64 = 0x00C0_FFEE_0000_0001;
    if !python_peers_available("zenoh", "eclipse-zenoh") {
        return;
    }
    let hosts = TwoHosts::new("bridge-python");
    let names = ServiceNames::new(&hosts.plant_prefix).unwrap();
    // The test is the plant; the plant's host's bridge puts its states on the link.
    let plant = PlantPorts::open(&names, "test-plant").unwrap();
    let mut bridge = hosts.plant_bridge("bridge-a.log");
    bridge.wait_for_log("bridging", STARTUP);
    let q: [f64; CHANNELS] = std::array::from_fn(|i| (i as f64 + 1.0) * -0.375 + 1e-9);
    let q_true: [f64; CHANNELS] = std::array::from_fn(|i| (i as f64 - 4.0) * 0.625 - 1e-7);
    const FRESH_MASK: u32 = 0b1_1100_0001;

    let mut seq = 0;
    let stdout = run_python_peer(
        "zenoh_state_client.py",
        &[&hosts.endpoint, &hosts.name, "30"],
        Duration::from_secs(60),
        || {
            let mut state = PlantState::at_rest(
                RUN_ID,
                seq,
                PERIOD_NS,
                auvms_runtime::clock::monotonic_now_ns(),
            );
            state.q = q;
            state.q_true = q_true;
            state.fresh_mask = FRESH_MASK;
            plant.publish_state(&state).unwrap();
            seq += 1;
            std::thread::sleep(Duration::from_millis(2));
        },
    );
    let decoded: serde_json::Value = serde_json::from_str(stdout.trim()).expect("one JSON line");
    eprintln!("the Python client decoded: {decoded}");

    assert_eq!(decoded["key"], format!("auvms/{}/state", hosts.name));
    assert_eq!(decoded["protocol_version"], PROTOCOL_VERSION);
    assert_eq!(decoded["message_size"], size_of::<PlantState>());
    assert_eq!(decoded["run_id"], RUN_ID);
    let got_seq = decoded["seq"].as_u64().unwrap();
    assert!(got_seq < seq, "a sequence number the test sent");
    assert_eq!(decoded["sim_time_ns"], got_seq * PERIOD_NS);
    let got_bits: Vec<u64> = decoded["q_bits"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(got_bits, q.map(f64::to_bits), "q decoded bit for bit");
    assert_eq!(decoded["fresh_mask"], FRESH_MASK);
    let got_true_bits: Vec<u64> = decoded["q_true_bits"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(
        got_true_bits,
        q_true.map(f64::to_bits),
        "q_true decoded bit for bit"
    );
    stop_bridge(&mut bridge);
}
