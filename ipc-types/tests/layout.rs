//! Pins the messages' layouts: an accidental change of a field must fail here, and then bump
//! `PROTOCOL_VERSION` and the `.vN` of the type names.

use std::mem::{align_of, size_of};

use ipc_types::{ControlCommand, Header, PlantState, Telemetry, TickTiming, PROTOCOL_VERSION};

#[test]
fn header_layout_is_pinned() {
    assert_eq!(size_of::<Header>(), 32);
    assert_eq!(align_of::<Header>(), 8);
    assert_eq!(std::mem::offset_of!(Header, run_id), 8);
    assert_eq!(std::mem::offset_of!(Header, publish_time_ns), 24);
}

#[test]
fn plant_state_layout_is_pinned() {
    assert_eq!(size_of::<PlantState>(), 624);
    assert_eq!(align_of::<PlantState>(), 8);
    assert_eq!(std::mem::offset_of!(PlantState, q), 40);
    assert_eq!(std::mem::offset_of!(PlantState, u_applied), 328);
    assert_eq!(std::mem::offset_of!(PlantState, flags), 416);
    assert_eq!(std::mem::offset_of!(PlantState, fresh_mask), 420);
    assert_eq!(std::mem::offset_of!(PlantState, q_true), 424);
    assert_eq!(std::mem::offset_of!(PlantState, qd_true), 496);
    assert_eq!(std::mem::offset_of!(PlantState, announced), 568);
    assert_eq!(size_of::<ipc_types::PlantAnnouncement>(), 56);
}

#[test]
fn control_command_layout_is_pinned() {
    assert_eq!(size_of::<ControlCommand>(), 384);
    assert_eq!(align_of::<ControlCommand>(), 8);
    assert_eq!(std::mem::offset_of!(ControlCommand, u), 48);
    assert_eq!(std::mem::offset_of!(ControlCommand, mode), 120);
    assert_eq!(std::mem::offset_of!(ControlCommand, actuators), 128);
    use ipc_types::ActuatorCommand;
    assert_eq!(size_of::<ActuatorCommand>(), 256);
    assert_eq!(std::mem::offset_of!(ActuatorCommand, wrench_attained), 48);
    assert_eq!(std::mem::offset_of!(ActuatorCommand, thrusts_n), 96);
    assert_eq!(
        std::mem::offset_of!(ActuatorCommand, thruster_commands),
        160
    );
    assert_eq!(
        std::mem::offset_of!(ActuatorCommand, joint_torques_n_m),
        224
    );
    assert_eq!(std::mem::offset_of!(ActuatorCommand, thruster_count), 248);
}

#[test]
fn telemetry_layout_is_pinned() {
    assert_eq!(size_of::<TickTiming>(), 48);
    assert_eq!(size_of::<Telemetry>(), 1200);
    assert_eq!(std::mem::offset_of!(Telemetry, thrusts_n), 1128);
    assert_eq!(std::mem::offset_of!(Telemetry, thruster_count), 1192);
    assert_eq!(std::mem::offset_of!(Telemetry, law), 968);
    assert_eq!(std::mem::offset_of!(Telemetry, fresh_mask), 976);
    assert_eq!(std::mem::offset_of!(Telemetry, q_true), 984);
    assert_eq!(std::mem::offset_of!(Telemetry, qd_true), 1056);
    assert_eq!(align_of::<Telemetry>(), 8);
    assert_eq!(std::mem::offset_of!(Telemetry, timing), 912);
}

#[test]
fn control_messages_layout_is_pinned() {
    use ipc_types::{ControlRequest, ControlResponse};
    assert_eq!(size_of::<ControlRequest>(), 80);
    assert_eq!(std::mem::offset_of!(ControlRequest, value), 72);
    assert_eq!(size_of::<ControlResponse>(), 296);
    assert_eq!(std::mem::offset_of!(ControlResponse, message), 136);
}

#[test]
fn external_reference_layout_is_pinned() {
    use ipc_types::ExternalReference;
    assert_eq!(size_of::<ExternalReference>(), 120);
    assert_eq!(align_of::<ExternalReference>(), 8);
    assert_eq!(std::mem::offset_of!(ExternalReference, q), 32);
    assert_eq!(std::mem::offset_of!(ExternalReference, channel_mask), 104);
    assert_eq!(
        std::mem::offset_of!(ExternalReference, dropped_at_source),
        112
    );
}

#[test]
fn type_names_carry_the_protocol_version() {
    use iceoryx2::prelude::ZeroCopySend;
    let suffix = format!(".v{PROTOCOL_VERSION}");
    // SAFETY: type_name only returns the string given to the derive.
    let names = unsafe {
        [
            PlantState::type_name(),
            ControlCommand::type_name(),
            Telemetry::type_name(),
            ipc_types::ControlRequest::type_name(),
            ipc_types::ControlResponse::type_name(),
            ipc_types::ExternalReference::type_name(),
        ]
    };
    for name in names {
        assert!(name.ends_with(&suffix), "{name} lacks {suffix}");
    }
}

#[test]
fn header_check_refuses_other_versions_and_sizes() {
    let good = Header::new::<PlantState>(7, 0, 0);
    assert!(good.check::<PlantState>().is_ok());
    assert!(good.check::<ControlCommand>().is_err());
    let old = Header {
        protocol_version: PROTOCOL_VERSION + 1,
        ..good
    };
    assert!(old.check::<PlantState>().is_err());
}
