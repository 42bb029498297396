//! The build graph stays cheap for a newcomer: the README's two commands resolve every
//! dependency's features the same way, so whichever runs second rebuilds only the project's own
//! crates; and every dependency a crate declares is used by it.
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
    command.args(["tree", "--offline", "--locked", "--prefix", "none", "-f", "{p}|{f}"]);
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

/// The `[dependencies]` and `[dev-dependencies]` names of every workspace member, with the
/// folder of its sources.
fn declared_dependencies() -> Vec<(String, PathBuf, Vec<String>)> {
    let output = cargo()
        .args(["metadata", "--offline", "--locked", "--no-deps", "--format-version", "1"])
        .output()
        .expect("cargo metadata runs");
    assert!(output.status.success(), "cargo metadata failed");
    let metadata: serde_json::Value =
        serde_json::from_slice(&output.stdout).expect("cargo metadata prints JSON");
    let packages = metadata["packages"].as_array().expect("packages");
    packages
        .iter()
        .map(|package| {
            let name = package["name"].as_str().expect("name").to_owned();
            let manifest = PathBuf::from(package["manifest_path"].as_str().expect("manifest"));
            let dir = manifest.parent().expect("manifest folder").to_owned();
            let deps = package["dependencies"]
                .as_array()
                .expect("dependencies")
                .iter()
                .map(|dep| {
                    let renamed = dep["rename"].as_str();
                    renamed
                        .unwrap_or_else(|| dep["name"].as_str().expect("dep name"))
                        .to_owned()
                })
                .collect();
            (name, dir, deps)
        })
        .collect()
}

fn rust_sources(dir: &Path, out: &mut String) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            if path.file_name().is_some_and(|n| n != "target") {
                rust_sources(&path, out);
            }
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push_str(&std::fs::read_to_string(&path).unwrap_or_default());
            out.push('\n');
        }
    }
}

/// Whether `source` names the crate `lib` as a path, a `use`, a macro or an `extern crate`.
fn mentions(source: &str, lib: &str) -> bool {
    source.match_indices(lib).any(|(at, _)| {
        let before = source[..at].chars().next_back();
        let after = &source[at + lib.len()..];
        let starts_word = before.is_none_or(|c| !(c.is_alphanumeric() || c == '_'));
        starts_word && (after.starts_with("::") || after.starts_with(';') || after.starts_with(" as"))
    })
}

#[test]
fn every_declared_dependency_is_used_by_its_crate() {
    // Used without being named in Rust: the workspace-hack exists for its features alone.
    const NOT_NAMED_IN_CODE: [&str; 1] = ["auvms-workspace-hack"];
    let mut unused = Vec::new();
    for (package, dir, deps) in declared_dependencies() {
        let mut source = String::new();
        rust_sources(&dir, &mut source);
        for dep in deps {
            if NOT_NAMED_IN_CODE.contains(&dep.as_str()) {
                continue;
            }
            if !mentions(&source, &dep.replace('-', "_")) {
                unused.push(format!("{package} declares {dep} but never names it"));
            }
        }
    }
    assert!(unused.is_empty(), "unused dependencies:\n{}", unused.join("\n"));
}

/// The `[[test]]` targets of every workspace member: (crate folder, source files).
fn test_targets() -> Vec<(PathBuf, Vec<PathBuf>)> {
    let output = cargo()
        .args(["metadata", "--offline", "--locked", "--no-deps", "--format-version", "1"])
        .output()
        .expect("cargo metadata runs");
    assert!(output.status.success(), "cargo metadata failed");
    let metadata: serde_json::Value =
        serde_json::from_slice(&output.stdout).expect("cargo metadata prints JSON");
    metadata["packages"]
        .as_array()
        .expect("packages")
        .iter()
        .map(|package| {
            let manifest = PathBuf::from(package["manifest_path"].as_str().expect("manifest"));
            let sources = package["targets"]
                .as_array()
                .expect("targets")
                .iter()
                .filter(|t| t["kind"].as_array().is_some_and(|k| k.contains(&"test".into())))
                .map(|t| PathBuf::from(t["src_path"].as_str().expect("src_path")))
                .collect();
            (manifest.parent().expect("folder").to_owned(), sources)
        })
        .collect()
}

/// Each crate links its integration tests once: `tests/main.rs` declares them as modules, and
/// only a test that needs a process of its own (a counting global allocator) is a binary of its
/// own. With `autotests = false`, a file under `tests/` that neither is a target nor is declared
/// in `main.rs` would silently never run: this test catches it.
#[test]
fn every_integration_test_file_runs_in_one_binary_per_crate() {
    let mut stray = Vec::new();
    for (dir, targets) in test_targets() {
        let tests = dir.join("tests");
        let Ok(entries) = std::fs::read_dir(&tests) else {
            continue;
        };
        let main = std::fs::read_to_string(tests.join("main.rs")).unwrap_or_default();
        for entry in entries.flatten() {
            let path = entry.path();
            let Some(stem) = path.file_stem().and_then(|s| s.to_str()) else {
                continue;
            };
            if path.extension().is_none_or(|e| e != "rs") || stem == "main" {
                continue;
            }
            let declared = main.lines().any(|l| l.trim() == format!("mod {stem};"));
            if !declared && !targets.contains(&path) {
                stray.push(path.display().to_string());
            }
        }
        let separate = targets.iter().filter(|t| !t.ends_with("tests/main.rs")).count();
        let allocator_tests = targets
            .iter()
            .filter(|t| {
                std::fs::read_to_string(t).is_ok_and(|s| s.contains("#[global_allocator]"))
            })
            .count();
        if separate > allocator_tests {
            stray.push(format!(
                "{}: {separate} test binaries besides tests/main.rs, only {allocator_tests} of \
                 them with a global allocator of their own",
                dir.display()
            ));
        }
    }
    assert!(stray.is_empty(), "integration tests outside one binary per crate:\n{}", stray.join("\n"));
}
