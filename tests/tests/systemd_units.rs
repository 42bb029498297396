//! `systemd-analyze verify` accepts the shipped unit files.
//!
//! The units name `/usr/local/bin/auvms-*`, which `verify` requires to exist, so they are
//! checked inside a scratch root holding the built binaries at those paths and the host's own
//! systemd units (for `sysinit.target` and friends). `verify` reports bad keys and values on
//! stderr but still exits 0, so stderr must be empty too.

use std::path::{Path, PathBuf};
use std::process::Command;

const UNITS: [&str; 2] = ["auvms-plant.service", "auvms-controller.service"];
const BINARIES: [&str; 2] = ["auvms-plant", "auvms-controller"];

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_owned()
}

/// The directory holding the workspace's binaries for the profile these tests run in.
fn binary_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().unwrap().parent().unwrap().to_owned()
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        let kind = entry.file_type().unwrap();
        if kind.is_dir() {
            copy_dir(&entry.path(), &target);
        } else if kind.is_symlink() {
            let link = std::fs::read_link(entry.path()).unwrap();
            let _ = std::os::unix::fs::symlink(link, &target);
        } else {
            std::fs::copy(entry.path(), &target).unwrap();
        }
    }
}

#[test]
fn systemd_analyze_verify_accepts_both_units() {
    let Ok(version) = Command::new("systemd-analyze").arg("--version").output() else {
        panic!("systemd-analyze is not installed (Debian: apt-get install systemd); .ci/run installs it");
    };
    assert!(version.status.success());

    let root = std::env::temp_dir().join(format!("auvms-unit-root-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let bin = root.join("usr/local/bin");
    std::fs::create_dir_all(&bin).unwrap();
    for name in BINARIES {
        let built = binary_dir().join(name);
        assert!(built.exists(), "{} not built", built.display());
        std::fs::copy(&built, bin.join(name)).unwrap();
    }
    copy_dir(
        Path::new("/usr/lib/systemd/system"),
        &root.join("usr/lib/systemd/system"),
    );
    let units = root.join("etc/systemd/system");
    std::fs::create_dir_all(&units).unwrap();
    for unit in UNITS {
        std::fs::copy(
            repo_root().join("deploy/systemd").join(unit),
            units.join(unit),
        )
        .unwrap();
    }

    let output = Command::new("systemd-analyze")
        .arg("verify")
        .arg(format!("--root={}", root.display()))
        .args(UNITS.map(|u| format!("/etc/systemd/system/{u}")))
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&root);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "verify failed: {stderr}");
    assert!(stderr.trim().is_empty(), "verify complained: {stderr}");
}

#[test]
fn units_keep_iceoryx2_shared_between_the_services() {
    for unit in UNITS {
        let text = std::fs::read_to_string(repo_root().join("deploy/systemd").join(unit)).unwrap();
        let active = |key: &str| text.lines().any(|l| l.trim_start().starts_with(key));
        for required in [
            "Type=notify",
            "WatchdogSec=",
            "User=",
            "LimitRTPRIO=",
            "LimitMEMLOCK=infinity",
            "CPUAffinity=",
            "RemoveIPC=no",
        ] {
            assert!(active(required), "{unit} lacks {required}");
        }
        for forbidden in ["PrivateTmp=", "PrivateDevices="] {
            assert!(!active(forbidden), "{unit} sets {forbidden}");
        }
    }
}
