//! The comparison report: its number format, its phase table and its JSON.

use auvms_eval::metrics::{compute, PhaseName};
use auvms_eval::report::{short, ControllerReport, Report};
use auvms_eval::timing::{Mode, TimingReport};

#[test]
fn table_numbers_keep_four_significant_figures_at_every_magnitude() {
    assert_eq!(short(0.0), "0");
    assert_eq!(short(0.012345), "0.01235");
    assert_eq!(short(1.5), "1.500");
    assert_eq!(short(1234.5), "1234");
    assert_eq!(short(12345.0), "1.234e4");
    assert_eq!(short(-0.00012345), "-1.234e-4");
}
use auvms_eval::trace::{blank_telemetry, Trace};
use auvms_scenario::PayloadEvent;

#[test]
fn the_phase_table_has_a_row_per_phase_and_the_json_every_new_metric() {
    let ticks = (0..3000u64)
        .map(|k| {
            let mut t = blank_telemetry();
            t.sim_time_ns = k * 1_000_000;
            t.q[6] = 1e-5 * (k / 1000 + 1) as f64;
            t.q_true[6] = t.q[6];
            t
        })
        .collect();
    let payload = [PayloadEvent {
        mass_kg: 1.0,
        density_kg_m3: 2000.0,
        attach_s: 1.0,
        detach_s: Some(2.0),
    }];
    let metrics = compute(
        &Trace::new("t", ticks),
        &[1.0; ipc_types::CHANNELS],
        &|_| [0.0; 3],
        &payload,
    );
    let report = Report {
        task: "t".into(),
        mode: Mode::Inprocess,
        seed: 1,
        controllers: vec![(
            "fsmadrc (paper gains)".into(),
            ControllerReport {
                metrics,
                sim_wall_s: 1.0,
                real_time_factor: 3.0,
                timing: TimingReport {
                    wake_latency_ns: None,
                    round_trip_ns: None,
                    compute_ns: None,
                    missed_deadlines: 0,
                    stalls: None,
                },
            },
        )],
    };
    let table = report.phase_table();
    for (phase, error) in [
        (PhaseName::BeforePickup, "1.000e-5"),
        (PhaseName::Held, "2.000e-5"),
        (PhaseName::AfterDropoff, "3.000e-5"),
    ] {
        assert!(
            table.contains(&format!("| fsmadrc (paper gains) | {} |", phase.name())),
            "{table}"
        );
        assert!(table.contains(error), "{error} in {table}");
    }
    let json: serde_json::Value = serde_json::from_str(&report.to_json()).unwrap();
    let row = &json["controllers"]["fsmadrc (paper gains)"];
    for key in ["tracking_cost", "command_variation", "electrical_energy_j"] {
        assert!(row[key].is_f64(), "{key}: {row}");
    }
    assert_eq!(row["phases"][1]["phase"], "held");
}
