//! The shipped sensor suites against the sensing issue's done-when (docs/results.md,
//! "Sensing"): in process, deterministic, every law with its shipped gains.

use auvms_control::config::ControllerKind;
use auvms_eval::kinematics::EndEffector;
use auvms_eval::{metrics, trace::Trace};
use auvms_experiments::configs;
use ipc_types::CHANNELS;

/// What the done-when reads of one run.
struct Outcome {
    tracking_cost: f64,
    command_variation: f64,
    saturated_fraction: f64,
}

/// `kind` on `scenario` under the shipped policy.
fn run(kind: ControllerKind, scenario: &str) -> Outcome {
    let model = plant_sim::default_model();
    let ee = EndEffector::new(&model);
    let fk = |q: &[f64; CHANNELS]| ee.position_ned_m(q);
    let scenario = auvms_scenario::load_scenario(scenario).expect("shipped scenario");
    let config = configs::for_run(kind, &model, &scenario).expect("shipped config");
    let ticks = auvms_inprocess::run(&model, &scenario, &config).expect("run");
    let trace = Trace::new(kind.name(), ticks);
    assert!(!trace.went_safe(), "{} went safe", kind.name());
    let m = metrics::compute(&trace, &scenario.actuator_limits, &fk, &scenario.payload);
    assert!(m.tracking_cost.is_finite(), "{} diverged", kind.name());
    Outcome {
        tracking_cost: m.tracking_cost,
        command_variation: m.command_variation,
        saturated_fraction: m.saturated_fraction,
    }
}

/// The laws the sensing work was held to. The computed-torque PID is not among them: its
/// tuned set (tuned without sensors, like the others) saturates 17.7 % of Task I's ticks under
/// `task1_sensors`, where its derivative term, scaled by `M(q)`, passes the sensors' noise to
/// the command (docs/results.md, "A fair fight"); that is a finding about the law, reported
/// there, not a bar it meets.
const LAWS: [ControllerKind; 5] = [
    ControllerKind::Fsmadrc,
    ControllerKind::Smadrc,
    ControllerKind::Ladrc,
    ControllerKind::Pid,
    ControllerKind::Cflc,
];

#[test]
fn under_the_shipped_suites_no_law_saturates_and_fsmadrc_leads_at_no_more_variation() {
    for scenario in ["task1_sensors", "task2_sensors"] {
        let results = LAWS.map(|kind| (kind, run(kind, scenario)));
        let of = |k: ControllerKind| &results.iter().find(|(kind, _)| *kind == k).unwrap().1;
        for (kind, outcome) in &results {
            assert!(
                outcome.saturated_fraction <= 0.01,
                "{scenario}: {} saturated {:.2} %",
                kind.name(),
                100.0 * outcome.saturated_fraction
            );
        }
        let fsmadrc = of(ControllerKind::Fsmadrc);
        for baseline in [ControllerKind::Pid, ControllerKind::Cflc] {
            let other = of(baseline);
            assert!(
                fsmadrc.tracking_cost < other.tracking_cost
                    && fsmadrc.command_variation <= other.command_variation,
                "{scenario}: fsmadrc cost {} at variation {} against {} {} at {}",
                fsmadrc.tracking_cost,
                fsmadrc.command_variation,
                baseline.name(),
                other.tracking_cost,
                other.command_variation
            );
        }
    }
}
