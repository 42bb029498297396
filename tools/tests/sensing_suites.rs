//! The shipped sensor suites against what docs/results.md ("Sensing") says of them: in
//! process, deterministic, every law with its shipped gains.

use auvms_control::config::ControllerKind;
use auvms_tools::kinematics::EndEffector;
use auvms_tools::{configs, metrics, trace::Trace};
use ipc_types::CHANNELS;

/// Tracking cost and saturated fraction of `kind` on `scenario` under the shipped policy.
fn run(kind: ControllerKind, scenario: &str) -> (f64, f64) {
    let model = plant_sim::default_model();
    let ee = EndEffector::new(&model);
    let fk = |q: &[f64; CHANNELS]| ee.position_ned_m(q);
    let scenario = auvms_scenario::load_scenario(scenario).expect("shipped scenario");
    let config = configs::for_run(kind, &model, &scenario).expect("shipped config");
    let ticks = auvms_inprocess::run(&model, &scenario, &config).expect("run");
    let trace = Trace::new(kind.name(), ticks);
    let m = metrics::compute(&trace, &scenario.actuator_limits, &fk, &scenario.payload);
    assert!(m.tracking_cost.is_finite(), "{} diverged", kind.name());
    (m.tracking_cost, m.saturated_fraction)
}

#[test]
fn under_the_shipped_suites_fsmadrc_leads_and_only_cflc_saturates_over_one_percent() {
    for scenario in ["task1_sensors", "task2_sensors"] {
        let results = ControllerKind::ALL.map(|kind| (kind, run(kind, scenario)));
        let cost_of = |k: ControllerKind| results.iter().find(|(kind, _)| *kind == k).unwrap().1 .0;
        for (kind, (_, saturated)) in &results {
            // CFLC's tuned K_c is 41 times the x limit and it has no integral: it saturates
            // while the vehicle accelerates (docs/results.md, "Sensing", done-when).
            if *kind != ControllerKind::Cflc {
                assert!(
                    *saturated <= 0.01,
                    "{scenario}: {} saturated {:.2} %",
                    kind.name(),
                    100.0 * saturated
                );
            }
        }
        let fsmadrc = cost_of(ControllerKind::Fsmadrc);
        for baseline in [ControllerKind::Pid, ControllerKind::Cflc] {
            assert!(
                fsmadrc < cost_of(baseline),
                "{scenario}: fsmadrc {fsmadrc} against {} {}",
                baseline.name(),
                cost_of(baseline)
            );
        }
    }
}
