//! A peer with another protocol version or message layout is refused with an error that says so.

use std::time::Duration;

use auvms_ipc::PlantPorts;
use auvms_tests::{binary, unique_prefix, ChildGuard, ScratchDir};
use iceoryx2::prelude::*;
use ipc_types::{Header, PlantState, ServiceNames, PROTOCOL_VERSION};

/// What a future plant might publish: a new version of the state with another layout.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("auvms::PlantState.v5")]
#[repr(C)]
struct FuturePlantState {
    header: Header,
    q: [f64; 12],
}

const FOREIGN_VERSION: u32 = PROTOCOL_VERSION + 98;

#[test]
fn a_state_service_of_another_message_layout_is_refused_at_start_up() {
    let _machine = auvms_tests::machine_shared();
    let prefix = unique_prefix("layout-mismatch");
    let dir = ScratchDir::new("layout-mismatch");
    let names = ServiceNames::new(&prefix).unwrap();
    // A peer of another build opens the state service with its own type, through the same
    // latest-value QoS.
    let node = auvms_ipc::create_node("future-plant").unwrap();
    let _future_state =
        auvms_ipc::services::latest_value::<FuturePlantState>(&node, &names.plant_state()).unwrap();

    let mut controller = ChildGuard::spawn(
        &binary("auvms-controller"),
        &["--prefix", &prefix, "--runs", "1"],
        &dir.path().join("controller.log"),
    );
    let status = controller.wait_exit(Duration::from_secs(10));
    let log = controller.stderr();
    assert_eq!(status.code(), Some(2), "{log}");
    assert!(
        log.contains("different protocol version or message layout"),
        "{log}"
    );
    assert!(log.contains(&names.plant_state()), "{log}");

    let mut plant = ChildGuard::spawn(
        &binary("auvms-plant"),
        &["serve", "--prefix", &prefix, "--duration-s", "1"],
        &dir.path().join("plant.log"),
    );
    let status = plant.wait_exit(Duration::from_secs(10));
    let log = plant.stderr();
    assert_eq!(status.code(), Some(2), "{log}");
    assert!(
        log.contains("different protocol version or message layout"),
        "{log}"
    );
}

#[test]
fn a_state_stamped_with_another_protocol_version_is_refused_with_that_version_named() {
    let _machine = auvms_tests::machine_shared();
    let prefix = unique_prefix("version-mismatch");
    let dir = ScratchDir::new("version-mismatch");
    let names = ServiceNames::new(&prefix).unwrap();
    let mut controller = ChildGuard::spawn(
        &binary("auvms-controller"),
        &["--mode", "lockstep", "--prefix", &prefix],
        &dir.path().join("controller.log"),
    );
    controller.wait_for_log("serving lockstep", Duration::from_secs(10));

    let plant = PlantPorts::open(&names, "foreign-plant").unwrap();
    let mut state = PlantState::at_rest(7, 0, 1_000_000, auvms_runtime::clock::monotonic_now_ns());
    state.header.protocol_version = FOREIGN_VERSION;
    plant.publish_state(&state).unwrap();

    controller.wait_for_log(
        &format!(
            "peer speaks protocol version {FOREIGN_VERSION}, this build speaks {PROTOCOL_VERSION}"
        ),
        Duration::from_secs(10),
    );
    assert!(!controller.stderr().contains("run 7 started"));
}
