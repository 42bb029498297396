//! A control request reaches the controller's server and its answer comes back; a client with
//! no controller to ask is told so.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use auvms_ipc::{ControlClient, ControlError, ControllerPorts};
use ipc_types::{ControlOp, ControlRequest, ControlResponse, ControlStatus, Header, ServiceNames};

fn names(test: &str) -> ServiceNames {
    ServiceNames::new(&format!("ipc-control-{test}-{}", std::process::id())).unwrap()
}

#[test]
fn a_client_without_a_controller_is_told_so() {
    let result = ControlClient::open(&names("none"), "ctl-test");
    assert!(matches!(result, Err(ControlError::NoController { .. })));
}

#[test]
fn a_request_is_answered_by_the_server() {
    let names = names("answer");
    let (ready, stop) = (
        Arc::new(AtomicBool::new(false)),
        Arc::new(AtomicBool::new(false)),
    );
    let server = {
        let (names, ready, stop) = (names.clone(), ready.clone(), stop.clone());
        std::thread::spawn(move || {
            // The controller's side: its control server comes with its ports.
            let ports = ControllerPorts::open(&names, "ctl-test-server").unwrap();
            let server = ports.control();
            ready.store(true, Ordering::SeqCst);
            while !stop.load(Ordering::SeqCst) {
                server.serve(|request| ControlResponse {
                    header: Header::new::<ControlResponse>(0, request.header.seq, 0),
                    law: request.law,
                    status: if request.op == ControlOp::Switch as u32 {
                        ControlStatus::Ok as u32
                    } else {
                        ControlStatus::BadRequest as u32
                    },
                    ..ControlResponse::default()
                });
                std::thread::sleep(Duration::from_millis(1));
            }
        })
    };
    while !ready.load(Ordering::SeqCst) {
        std::thread::sleep(Duration::from_millis(1));
    }
    let client = ControlClient::open(&names, "ctl-test-client").unwrap();
    let response = client
        .request(
            &ControlRequest::switch(7, ipc_types::LawId::Pid),
            Duration::from_secs(5),
        )
        .unwrap();
    stop.store(true, Ordering::SeqCst);
    server.join().unwrap();
    assert_eq!(response.header.seq, 7);
    assert_eq!(response.law, ipc_types::LawId::Pid as u32);
    assert_eq!(response.status, ControlStatus::Ok as u32);
}
