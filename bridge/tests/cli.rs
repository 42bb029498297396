//! Bad arguments end `auvms-bridge` with exit code 2 and a message that names the problem.

use std::process::Command;

fn bridge(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_auvms-bridge"))
        .args(args)
        .env("AUVMS_LOG", "error")
        .output()
        .expect("auvms-bridge starts");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_bridge_without_endpoints_is_refused() {
    let (code, stderr) = bridge(&["--side", "plant", "--prefix", "cli-no-endpoint"]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("--listen, --connect"), "{stderr}");
}

#[test]
fn an_endpoint_of_another_protocol_is_named() {
    let (code, stderr) = bridge(&[
        "--side",
        "controller",
        "--prefix",
        "cli-udp",
        "--connect",
        "udp/127.0.0.1:1",
    ]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("udp/127.0.0.1:1"), "{stderr}");
}

#[test]
fn a_bad_prefix_or_name_is_named() {
    let (code, stderr) = bridge(&[
        "--side",
        "plant",
        "--prefix",
        "a b",
        "--listen",
        "tcp/127.0.0.1:0",
    ]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("\"a b\""), "{stderr}");
    let (code, stderr) = bridge(&[
        "--side",
        "plant",
        "--prefix",
        "ok",
        "--name",
        "x/*",
        "--listen",
        "tcp/127.0.0.1:0",
    ]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("\"x/*\""), "{stderr}");
}

#[test]
fn an_unknown_side_is_refused_by_the_parser() {
    let (code, stderr) = bridge(&["--side", "both", "--listen", "tcp/127.0.0.1:0"]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("both"), "{stderr}");
}
