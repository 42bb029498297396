//! The plant calls the serve loop makes every tick (write, advance, read) allocate nothing,
//! faults included: the loop's thread stays off the heap once it runs.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use auvms_plant::inject::{Fault, FaultyPlant};
use auvms_plant::loopback::LoopbackPlant;
use auvms_plant::Plant;
use auvms_runtime::MonotonicClock;
use ipc_types::CHANNELS;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

/// Counts the allocations of each thread, then defers to the system allocator.
struct Counting;

// SAFETY: every call is forwarded unchanged to `System`; counting touches only a
// thread-local `Cell` with a const initialiser, which never allocates.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

/// A NaN window inside the run, so the fault path runs too.
const FAULTS: [Fault; 1] = [Fault::Nan {
    at_s: 0.01,
    duration_s: 0.01,
}];

/// Runs every period of `plant` as the serve loop does; the allocations it made.
fn allocations_of_a_run(plant: &mut impl Plant) -> u64 {
    let periods = plant.run_periods().unwrap();
    let before = allocations();
    let _ = plant.read();
    for k in 0..periods {
        let u = [(k as f64 * 0.1).sin(); CHANNELS];
        let _ = plant.write(&u);
        let _ = plant.write_thrusters(&[(k as f64 * 0.3).cos() * 40.0; ipc_types::MAX_THRUSTERS]);
        let _ = plant.advance();
        let _ = std::hint::black_box(plant.read());
    }
    allocations() - before
}

fn short_task1() -> auvms_scenario::Scenario {
    let mut scenario = auvms_scenario::load_scenario("task1").unwrap();
    scenario.duration_s = 0.05;
    scenario.payload.clear();
    scenario
}

#[test]
fn the_counter_sees_an_allocation() {
    let before = allocations();
    std::hint::black_box(vec![1_u8]);
    assert_eq!(allocations() - before, 1);
}

#[test]
fn a_faulty_loopback_plant_runs_without_allocating() {
    let mut plant = FaultyPlant::new(
        LoopbackPlant::new(&short_task1()),
        &FAULTS,
        MonotonicClock::new(),
    );
    assert_eq!(allocations_of_a_run(&mut plant), 0);
}

#[cfg(feature = "simulator")]
#[test]
fn a_faulty_simulated_plant_runs_without_allocating() {
    let model = plant_sim::default_model();
    let inner = auvms_plant::simulated::SimulatedPlant::new(&model, &short_task1()).unwrap();
    let mut plant = FaultyPlant::new(inner, &FAULTS, MonotonicClock::new());
    assert_eq!(allocations_of_a_run(&mut plant), 0);
}

#[cfg(feature = "simulator")]
#[test]
fn a_simulated_vehicle_on_thrusters_with_a_failure_runs_without_allocating() {
    let mut scenario = short_task1();
    scenario.actuation = Some(auvms_scenario::ActuationSpec {
        vehicle: "paper_8_vectored".into(),
        failures: vec![auvms_scenario::ThrusterFailure {
            thruster: 0,
            at_s: 0.02,
            efficiency: 0.0,
            known_to_allocator: false,
        }],
    });
    let model = plant_sim::default_model();
    let inner = auvms_plant::simulated::SimulatedPlant::new(&model, &scenario).unwrap();
    let mut plant = FaultyPlant::new(inner, &FAULTS, MonotonicClock::new());
    assert_eq!(allocations_of_a_run(&mut plant), 0);
    let thrusts = plant.inner().simulator().thrusts_n().expect("a vehicle");
    assert_eq!(thrusts[0], 0.0, "the failed thruster delivers nothing");
    assert!(thrusts[1..].iter().all(|t| *t != 0.0), "{thrusts:?}");
}
