//! The real binaries a run starts, found next to the `auvms` executable
//! ([`auvms_process::sibling_binary`]) and built first under `cargo run` when missing.

use std::path::Path;
use std::process::Command;

use auvms_process::sibling_binary;

use super::RunError;

/// The plant simulator binary.
pub const PLANT_BIN: &str = "auvms-plant";
/// The controller daemon binary.
pub const CONTROLLER_BIN: &str = "auvms-controller";
/// The ROS 2 node, plant and robot binary (`auvms run --via ros2`).
pub const ROS2_BIN: &str = "auvms-ros2";

/// Under `cargo run` (the README's command), builds the plant and controller binaries next to
/// `auvms` when they are missing: `cargo run -p auvms-tools` builds only this package's binary.
/// Off when `AUVMS_NO_BUILD` is set (the tests, which must not wait on cargo's lock). With
/// `ros2`, `auvms-ros2` too.
pub fn build_missing_binaries(ros2: bool) -> Result<(), RunError> {
    let needed: &[&str] = if ros2 {
        &[PLANT_BIN, CONTROLLER_BIN, ROS2_BIN]
    } else {
        &[PLANT_BIN, CONTROLLER_BIN]
    };
    let missing = needed.iter().any(|name| sibling_binary(name).is_err());
    let (Some(cargo), Some(manifest_dir)) = (
        std::env::var_os("CARGO"),
        std::env::var_os("CARGO_MANIFEST_DIR"),
    ) else {
        return Ok(());
    };
    if !missing || std::env::var_os("AUVMS_NO_BUILD").is_some() {
        return Ok(());
    }
    let release = std::env::current_exe()
        .ok()
        .and_then(|exe| exe.parent().map(|d| d.ends_with("release")))
        .unwrap_or(false);
    let workspace = Path::new(&manifest_dir).join("..").join("Cargo.toml");
    eprintln!("auvms: building {PLANT_BIN} and {CONTROLLER_BIN} (first run)");
    let mut command = Command::new(cargo);
    command.args(["build", "-p", "auvms-plant", "-p", "auvms-daemon"]);
    if ros2 {
        command.args(["-p", "auvms-ros2"]);
    }
    command.args(["--bins", "--manifest-path"]);
    command.arg(&workspace);
    if release {
        command.arg("--release");
    }
    let status = command.status().map_err(|e| RunError::Binary {
        name: "cargo".into(),
        reason: format!("cannot build the plant and controller binaries: {e}"),
    })?;
    if !status.success() {
        return Err(RunError::Binary {
            name: "cargo".into(),
            reason: format!("building the plant and controller binaries failed ({status})"),
        });
    }
    Ok(())
}
