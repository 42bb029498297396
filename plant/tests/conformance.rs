//! The [`Plant`](auvms_plant::Plant) conformance checks, run against every plant this crate
//! serves: the loopback stub, the simulator, and the simulator inside a `FaultyPlant` with no
//! faults (what `serve` runs).

use auvms_plant::conformance::InitialState;
use auvms_plant::loopback::LoopbackPlant;
use auvms_scenario::Scenario;

/// Short runs keep the checks fast: 50 periods of 1 ms.
const RUN_S: f64 = 0.05;

/// Task I cut to [`RUN_S`].
fn short_task1() -> Scenario {
    let mut scenario = auvms_scenario::load_scenario("task1").unwrap();
    scenario.duration_s = RUN_S;
    scenario.payload.retain(|p| p.attach_s <= RUN_S);
    scenario
}

fn initial() -> InitialState {
    let scenario = short_task1();
    InitialState {
        q: scenario.initial.q,
        qd: scenario.initial.qd,
    }
}

fn loopback() -> LoopbackPlant {
    LoopbackPlant::new(&short_task1())
}

auvms_plant::conformance_tests!(loopback_stub, loopback, initial());

#[cfg(feature = "simulator")]
mod with_the_simulator {
    use super::*;
    use auvms_plant::inject::FaultyPlant;
    use auvms_plant::simulated::SimulatedPlant;
    use auvms_plant::{Plant, PlantReading};
    use auvms_runtime::MonotonicClock;

    fn simulator() -> SimulatedPlant {
        SimulatedPlant::new(&plant_sim::default_model(), &short_task1()).unwrap()
    }

    fn simulator_without_faults() -> FaultyPlant<SimulatedPlant> {
        FaultyPlant::new(simulator(), &[], MonotonicClock::new())
    }

    auvms_plant::conformance_tests!(simulated, simulator, initial());
    auvms_plant::conformance_tests!(in_a_faulty_plant, simulator_without_faults, initial());

    /// What serve publishes with no `--inject` is what the simulator computes, bit for bit.
    #[test]
    fn a_faulty_plant_without_faults_reports_exactly_what_the_simulator_does() {
        let mut bare = simulator();
        let mut wrapped = simulator_without_faults();
        let bits = |r: PlantReading| (r.time_ns, r.q.map(f64::to_bits), r.qd.map(f64::to_bits));
        let periods = bare.run_periods().unwrap();
        for k in 0..periods {
            let u = [(k as f64 * 0.3).sin() * 50.0; ipc_types::CHANNELS];
            bare.write(&u).unwrap();
            wrapped.write(&u).unwrap();
            bare.advance().unwrap();
            wrapped.advance().unwrap();
            assert_eq!(
                bits(bare.read().unwrap()),
                bits(wrapped.read().unwrap()),
                "tick {k}"
            );
        }
    }
}
