//! The compute step times every controller's step and the plant's.

use auvms_bench::compute::run;
use auvms_control::ControllerKind;

const STEPS: usize = 200;

#[test]
fn every_controller_and_the_plant_get_one_sample_per_step() {
    let run = run(STEPS).unwrap();
    assert_eq!(run.controllers.len(), ControllerKind::ALL.len());
    for (kind, histogram) in &run.controllers {
        assert_eq!(histogram.len(), STEPS as u64, "{kind}");
    }
    assert_eq!(
        run.plant_step.len(),
        (STEPS * ControllerKind::ALL.len()) as u64
    );
}
