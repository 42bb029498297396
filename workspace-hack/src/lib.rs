//! No code: this crate exists for its `Cargo.toml`. Every workspace member depends on it, and it
//! turns on, for each third-party dependency, the union of the features the workspace uses.
//! So `cargo run -p auvms-tools` and `cargo test --workspace` build every dependency with the
//! same features, and whichever runs second rebuilds only the project's own crates.
//!
//! Managed by cargo-hakari: after adding a dependency or a feature, run `cargo hakari generate`
//! (and `cargo hakari manage-deps` for a new member). The `build_graph` test of `auvms-tests`
//! fails while the features drift.
