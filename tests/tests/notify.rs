//! systemd's notification protocol against a fake `NOTIFY_SOCKET`: the controller says
//! `READY=1` once it is up, pings `WATCHDOG=1` while its loop advances, and falls silent when
//! the loop stalls (the hidden `--test-stall-after-ticks` hook).

use std::os::unix::net::UnixDatagram;
use std::time::{Duration, Instant};

use auvms_tests::{binary, unique_prefix, ChildGuard, ScratchDir};

/// `WATCHDOG_USEC` given to the controller: pings every half of it.
const WATCHDOG_USEC: &str = "100000";
const PING_INTERVAL: Duration = Duration::from_millis(50);
/// The loop stalls after this many ticks (about 1.5 s of a served run).
const STALL_AFTER_TICKS: &str = "1500";
const PINGS_BEFORE_STALL: usize = 5;

fn receive(socket: &UnixDatagram) -> Option<String> {
    let mut buffer = [0u8; 256];
    socket
        .recv(&mut buffer)
        .ok()
        .map(|n| String::from_utf8_lossy(&buffer[..n]).into_owned())
}

#[test]
fn the_controller_is_ready_pings_while_its_loop_advances_and_stops_pinging_when_it_stalls() {
    let _machine = auvms_tests::machine_alone();
    let prefix = unique_prefix("notify");
    let dir = ScratchDir::new("notify");
    let socket_path = dir.path().join("notify.sock");
    let socket = UnixDatagram::bind(&socket_path).unwrap();
    socket
        .set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    let out = dir.path().join("timing");
    let mut controller = ChildGuard::spawn_with_env(
        &binary("auvms-controller"),
        &[
            "--prefix",
            &prefix,
            "--output-dir",
            out.to_str().unwrap(),
            "--test-stall-after-ticks",
            STALL_AFTER_TICKS,
        ],
        &[
            ("NOTIFY_SOCKET", socket_path.to_str().unwrap()),
            ("WATCHDOG_USEC", WATCHDOG_USEC),
        ],
        &dir.path().join("controller.log"),
    );
    assert_eq!(
        receive(&socket).as_deref(),
        Some("READY=1"),
        "{}",
        controller.stderr()
    );
    assert!(
        controller.stderr().contains("serving realtime"),
        "READY=1 before the ports were up:\n{}",
        controller.stderr()
    );
    let _plant = ChildGuard::spawn(
        &binary("auvms-plant"),
        &["serve", "--prefix", &prefix, "--duration-s", "30"],
        &dir.path().join("plant.log"),
    );

    let mut pings = 0;
    let start = Instant::now();
    socket.set_read_timeout(Some(PING_INTERVAL * 10)).unwrap();
    while let Some(message) = receive(&socket) {
        assert_eq!(message, "WATCHDOG=1");
        pings += 1;
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "pings never stopped"
        );
    }
    // recv timed out: ten ping intervals without a ping.
    assert!(
        pings >= PINGS_BEFORE_STALL,
        "only {pings} pings before the stall:\n{}",
        controller.stderr()
    );
    assert!(
        controller.is_running(),
        "the stalled daemon is still up, just silent"
    );
}

/// The plant's freeze lasts this long; its watchdog must fall silent meanwhile.
const PLANT_FREEZE: &str = "freeze@0.5:1.5";

#[test]
fn the_plant_is_ready_pings_while_it_runs_and_falls_silent_while_frozen() {
    let _machine = auvms_tests::machine_alone();
    let prefix = unique_prefix("notify-plant");
    let dir = ScratchDir::new("notify-plant");
    let socket_path = dir.path().join("notify.sock");
    let socket = UnixDatagram::bind(&socket_path).unwrap();
    socket
        .set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    let plant = ChildGuard::spawn_with_env(
        &binary("auvms-plant"),
        &[
            "serve",
            "--prefix",
            &prefix,
            "--duration-s",
            "3",
            "--inject",
            PLANT_FREEZE,
        ],
        &[
            ("NOTIFY_SOCKET", socket_path.to_str().unwrap()),
            ("WATCHDOG_USEC", WATCHDOG_USEC),
        ],
        &dir.path().join("plant.log"),
    );
    assert_eq!(
        receive(&socket).as_deref(),
        Some("READY=1"),
        "{}",
        plant.stderr()
    );
    socket.set_read_timeout(Some(PING_INTERVAL * 10)).unwrap();
    let mut pings = 0;
    while let Some(message) = receive(&socket) {
        assert_eq!(message, "WATCHDOG=1");
        pings += 1;
        assert!(pings < 1000, "pings never stopped");
    }
    assert!(
        pings >= PINGS_BEFORE_STALL,
        "only {pings} pings before the freeze"
    );
    // After the freeze the loop advances again, and so do the pings.
    socket
        .set_read_timeout(Some(Duration::from_secs(3)))
        .unwrap();
    assert_eq!(
        receive(&socket).as_deref(),
        Some("WATCHDOG=1"),
        "{}",
        plant.stderr()
    );
}
