//! `auvms-plant simulate` writes what the library computes; bad arguments get one error
//! line and exit code 2.

use std::f64::consts::{FRAC_PI_3, FRAC_PI_6};
use std::process::Command;

use plant_sim::simulate::{csv_header, OpenLoopRun};

const BIN: &str = env!("CARGO_BIN_EXE_auvms-plant");
const DURATION_S: f64 = 0.5;
const Q0: [f64; 9] = [
    1.0, -2.0, 0.5, 0.05, -0.02, 0.3, FRAC_PI_3, FRAC_PI_6, 0.3491,
];

fn temp_path(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("auvms-cli-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn the_simulate_csv_agrees_with_the_library_row_by_row() {
    let csv = temp_path("run.csv");
    let q0 = Q0.map(|v| v.to_string()).join(",");
    let status = Command::new(BIN)
        .args(["simulate", "--duration", &DURATION_S.to_string()])
        .args(["--tau", "0=25,2=-5,5=1.5,7=0.2"])
        .args(["--current-speed", "0.3", "--current-heading", "-45"])
        .args(["--payload-mass", "3.25", "--q0", &q0])
        .arg("--csv")
        .arg(&csv)
        .status()
        .unwrap();
    assert!(status.success());
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), csv_header());
    assert!(csv_header().starts_with("t,q0,q1,") && csv_header().ends_with(",qd7,qd8"));

    let mut tau = [0.0; 9];
    tau[0] = 25.0;
    tau[2] = -5.0;
    tau[5] = 1.5;
    tau[7] = 0.2;
    let run = OpenLoopRun {
        duration_s: DURATION_S,
        tau,
        current_speed_m_s: 0.3,
        current_heading_deg: -45.0,
        payload_mass_kg: Some(3.25),
        q0: Q0,
    };
    let mut expected = Vec::new();
    run.run(&plant_sim::default_model(), |s| expected.push(*s))
        .unwrap();

    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 501, "one row per 1 ms, t = 0 included");
    for (row, s) in rows.iter().zip(&expected) {
        assert_eq!(row.len(), 19);
        assert_eq!(row[0], s.time_s);
        assert_eq!(&row[1..10], &s.q[..]);
        assert_eq!(&row[10..19], &s.qd[..]);
    }
    // It moved as pushed.
    assert!(rows.last().unwrap()[1] > Q0[0]);
}

fn refused(args: &[&str]) -> String {
    let out = Command::new(BIN).args(args).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{args:?}");
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    err
}

#[test]
fn a_channel_outside_zero_to_eight_is_refused() {
    let err = refused(&["simulate", "--tau", "9=1"]);
    assert!(err.contains("9=1") && err.contains("0..=8"), "{err}");
}

#[test]
fn a_q0_of_the_wrong_length_is_refused() {
    let err = refused(&["simulate", "--q0", "1,2,3"]);
    assert!(err.contains("--q0") && err.contains("9"), "{err}");
}

#[test]
fn a_missing_model_file_is_refused_by_name() {
    let err = refused(&["b0", "--model", "/nonexistent/model.toml"]);
    assert!(err.contains("/nonexistent/model.toml"), "{err}");
}

#[test]
fn a_bad_model_file_is_refused_by_key() {
    let path = temp_path("bad.toml");
    std::fs::write(
        &path,
        plant_sim::DEFAULT_MODEL_TOML.replacen("mass_kg = 60.0", "mass_kg = -1.0", 1),
    )
    .unwrap();
    let err = refused(&["simulate", "--model", path.to_str().unwrap()]);
    assert!(err.contains("vehicle.mass_kg"), "{err}");
}

#[test]
fn a_negative_duration_is_refused() {
    let err = refused(&["simulate", "--duration", "-1"]);
    assert!(err.contains("duration"), "{err}");
}

#[test]
fn b0_prints_the_inverse_mass_matrix_diagonal_per_channel() {
    let out = Command::new(BIN).arg("b0").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let b0 = plant_sim::nominal_b0(&plant_sim::default_model(), &[0.0; 9]);
    let printed: Vec<f64> = text
        .lines()
        .map(|l| {
            l.split("b0 = ")
                .nth(1)
                .unwrap()
                .split_whitespace()
                .next()
                .unwrap()
                .parse()
                .unwrap()
        })
        .collect();
    assert_eq!(printed.len(), 9);
    for (p, b) in printed.iter().zip(b0) {
        assert!(((p - b) / b).abs() < 1e-6, "{p} vs {b}");
    }
}
