//! The build graph stays cheap for a newcomer: the README's two commands resolve every
//! dependency's features the same way, so whichever runs second rebuilds only the project's own
//! crates.
//!
//! Features are kept unified by the `auvms-workspace-hack` crate (cargo-hakari's workspace-hack
//! pattern: one crate, depended on by every member, that turns on the union of the features the
//! workspace uses). When a dependency or a feature is added, `cargo hakari generate` rewrites it;
//! this test fails until that is done.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the tests crate sits in the workspace")
        .to_owned()
}

fn cargo() -> Command {
    let mut command = Command::new(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()));
    command.current_dir(workspace_root());
    command
}

/// `cargo tree` of `packages` (the whole workspace when empty) over the given edge kinds: every
/// package with the features it is built with, one entry per (package, feature set) unit.
fn features_of(packages: &[&str], edges: &str) -> BTreeMap<String, BTreeSet<String>> {
    let mut command = cargo();
    command.args([
        "tree",
        "--offline",
        "--locked",
        "--prefix",
        "none",
        "-f",
        "{p}|{f}",
    ]);
    command.args(["-e", edges]);
    if packages.is_empty() {
        command.arg("--workspace");
    }
    for package in packages {
        command.args(["-p", package]);
    }
    let output = command.output().expect("cargo tree runs");
    assert!(
        output.status.success(),
        "cargo tree failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let mut units: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for line in String::from_utf8_lossy(&output.stdout).lines() {
        let line = line.trim_end_matches(" (*)");
        let Some((package, features)) = line.split_once('|') else {
            continue;
        };
        // `name vX.Y.Z (/path)` for a path dependency: the name and version identify it.
        let id: String = package.split(' ').take(2).collect::<Vec<_>>().join(" ");
        units.entry(id).or_default().insert(features.to_owned());
    }
    units
}

/// Every package both builds share, with the feature sets that differ.
fn differences(
    a: &BTreeMap<String, BTreeSet<String>>,
    b: &BTreeMap<String, BTreeSet<String>>,
) -> Vec<String> {
    a.iter()
        .filter_map(|(id, fa)| {
            let fb = b.get(id)?;
            (fa != fb).then(|| format!("{id}: {fa:?} against {fb:?}"))
        })
        .collect()
}

#[test]
fn the_main_command_and_the_test_command_build_every_dependency_alike() {
    // `cargo test --workspace --release`: every member with its dev-dependencies.
    let tests = features_of(&[], "normal,build,dev");
    // `cargo run --release -p auvms-tools --bin auvms -- run task1`: the tools, then (first run
    // only) the plant and controller binaries it starts.
    let main = features_of(&["auvms-tools"], "normal,build");
    let binaries = features_of(&["auvms-plant", "auvms-daemon"], "normal,build");
    let mut drift = differences(&main, &tests);
    drift.extend(differences(&binaries, &tests));
    assert!(
        drift.is_empty(),
        "features differ between the README's commands (run `cargo hakari generate`):\n{}",
        drift.join("\n")
    );
}
