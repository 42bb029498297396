//! `auvms allocate` prints what the library's allocator gives, line for line, and refuses a bad
//! line with its number and exit status 2.

use std::io::Write;
use std::process::{Command, Output, Stdio};

use auvms_actuation::Actuation;
use serde_json::Value;

const AUVMS: &str = env!("CARGO_BIN_EXE_auvms");

const DEMANDS: &str = "100 0 0 0 0 0\n\
    # a comment, then a blank line\n\
    \n\
    2500, 1800, -400, 100, 0, 250\n\
    -300 150 900 -120 80 40\n";

fn allocate(args: &[&str], stdin: &str) -> Output {
    let mut child = Command::new(AUVMS)
        .arg("allocate")
        .args(args)
        .env("AUVMS_NO_BUILD", "1")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("auvms runs");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(stdin.as_bytes())
        .unwrap();
    child.wait_with_output().unwrap()
}

fn demands() -> Vec<[f64; 6]> {
    vec![
        [100.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [2500.0, 1800.0, -400.0, 100.0, 0.0, 250.0],
        [-300.0, 150.0, 900.0, -120.0, 80.0, 40.0],
    ]
}

#[test]
fn allocate_prints_the_librarys_numbers_as_json_and_as_text() {
    let vehicle = Actuation::load("paper_8_vectored").unwrap();
    let output = allocate(&["--vehicle", "paper_8_vectored", "--json"], DEMANDS);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let lines: Vec<Value> = String::from_utf8(output.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let mut allocator = vehicle.allocator();
    let expected_lines = [1, 4, 5];
    assert_eq!(lines.len(), 3);
    for ((line, demand), number) in lines.iter().zip(demands()).zip(expected_lines) {
        let allocation = allocator.solve(&demand);
        assert_eq!(line["line"], number);
        let thrusts: Vec<f64> = serde_json::from_value(line["thrusts_n"].clone()).unwrap();
        assert_eq!(thrusts, allocation.thrusts_n.to_vec());
        let attained: Vec<f64> = serde_json::from_value(line["attained"].clone()).unwrap();
        assert_eq!(attained, allocation.attained.to_vec());
        assert_eq!(line["saturated"], allocation.saturated);
    }
    assert_eq!(lines[1]["saturated"], true);

    let output = allocate(&["--vehicle", "paper_8_vectored"], DEMANDS);
    assert!(output.status.success());
    let mut allocator = vehicle.allocator();
    for (line, demand) in String::from_utf8(output.stdout)
        .unwrap()
        .lines()
        .zip(demands())
    {
        let allocation = allocator.solve(&demand);
        let numbers: Vec<f64> = line.split(' ').filter_map(|w| w.parse().ok()).collect();
        let mut expected = allocation.thrusts_n.to_vec();
        expected.extend(allocation.attained);
        assert_eq!(numbers, expected, "{line}");
        assert!(
            line.ends_with(&format!("saturated {}", allocation.saturated)),
            "{line}"
        );
    }
}

#[test]
fn a_bad_line_is_named_with_its_number_and_exits_2() {
    for (input, problem) in [
        (
            "1 2 3 4 5 6\n1 2 3\n",
            "stdin line 2: 3 numbers, expected 6",
        ),
        (
            "1 2 3 4 5 six\n",
            "stdin line 1: field 6 \"six\" is not a finite number",
        ),
        ("\n1 2 3 4 5 NaN\n", "stdin line 2: field 6 \"NaN\""),
    ] {
        let output = allocate(&["--vehicle", "bluerov2_heavy_t200"], input);
        assert_eq!(output.status.code(), Some(2), "{input:?}");
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(stderr.contains(problem), "{stderr}");
    }
    let output = allocate(&["--vehicle", "no/such/vehicle.toml"], "");
    assert_eq!(output.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&output.stderr).contains("no/such/vehicle.toml"));
}
