//! A sweep run as shards and merged gives the same table and JSON results as one unsharded
//! run, bit for bit; shards of different sweeps, or a missing shard, are refused.

use std::path::Path;
use std::process::{Command, Output};

const AUVMS: &str = env!("CARGO_BIN_EXE_auvms");
const DRAWS: &str = "5";

fn auvms(args: &[&str]) -> Output {
    Command::new(AUVMS)
        .args(args)
        .env("AUVMS_NO_BUILD", "1")
        .output()
        .expect("auvms runs")
}

fn ok(output: Output) -> String {
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8(output.stdout).unwrap()
}

/// Task II cut short: every metric, a fraction of the time.
fn short_task(dir: &Path, duration: &str) -> String {
    let text = auvms_scenario::builtin::TASK2_TOML.replace("duration_s = 5.0", duration);
    let path = dir.join(format!("short-{}.toml", duration.len()));
    std::fs::write(&path, text).unwrap();
    path.to_string_lossy().into_owned()
}

fn without_timing(json: &str) -> serde_json::Value {
    let mut value: serde_json::Value = serde_json::from_str(json).unwrap();
    value.as_object_mut().unwrap().remove("timing");
    value
}

fn without_wall_time(table: &str) -> String {
    table
        .lines()
        .filter(|l| !l.starts_with("wall time"))
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn three_merged_shards_equal_one_unsharded_sweep_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let task = short_task(dir.path(), "duration_s = 0.4");
    let common = [
        "sweep",
        "--task",
        &task,
        "--seeds",
        DRAWS,
        "--controller",
        "all",
    ];
    let whole_json = ok(auvms(&[&common[..], &["--json"]].concat()));
    let whole_table = ok(auvms(&common));
    let shards = dir.path().join("shards");
    for shard in ["0/3", "1/3", "2/3"] {
        ok(auvms(
            &[
                &common[..],
                &["--shard", shard, "--out", shards.to_str().unwrap()],
            ]
            .concat(),
        ));
    }
    let merged_json = ok(auvms(&[
        "sweep",
        "merge",
        shards.to_str().unwrap(),
        "--json",
    ]));
    let merged_table = ok(auvms(&["sweep", "merge", shards.to_str().unwrap()]));
    assert_eq!(without_timing(&merged_json), without_timing(&whole_json));
    // The wins matrices survive the merge too: one per compared metric, one row per run entry
    // (both gain sets of the ADRC laws), each row's wins at most the draws.
    let whole = without_timing(&whole_json);
    let wins = whole["wins"].as_array().expect("wins");
    assert_eq!(wins[0]["metric"], "tracking_cost");
    assert!(wins.len() >= 5);
    let names = wins[0]["controllers"].as_array().unwrap();
    assert_eq!(names.len(), 9, "{names:?}");
    assert!(names.iter().any(|n| n == "fsmadrc (paper gains)"));
    let draws: u64 = DRAWS.parse().unwrap();
    for row in wins[0]["counts"].as_array().unwrap() {
        assert!(row
            .as_array()
            .unwrap()
            .iter()
            .all(|n| n.as_u64().unwrap() <= draws));
    }
    assert_eq!(
        without_wall_time(&merged_table),
        without_wall_time(&whole_table)
    );

    // A shard missing is named.
    std::fs::remove_file(shards.join("sweep-shard-1-of-3.json")).unwrap();
    let missing = auvms(&["sweep", "merge", shards.to_str().unwrap()]);
    assert!(!missing.status.success());
    let err = String::from_utf8_lossy(&missing.stderr);
    assert!(err.contains("shard 1 of 3 is missing"), "{err}");

    // A shard of another sweep (another scenario) is refused.
    let other = short_task(dir.path(), "duration_s = 0.35");
    ok(auvms(&[
        "sweep",
        "--task",
        &other,
        "--seeds",
        DRAWS,
        "--controller",
        "all",
        "--shard",
        "1/3",
        "--out",
        shards.to_str().unwrap(),
    ]));
    let mixed = auvms(&["sweep", "merge", shards.to_str().unwrap()]);
    assert!(!mixed.status.success());
    let err = String::from_utf8_lossy(&mixed.stderr);
    assert!(err.contains("cannot be merged"), "{err}");
}
