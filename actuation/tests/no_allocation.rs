//! A solve allocates nothing: 10,000 solves of random demands (saturated and not, with a
//! failed thruster and direction keeping) and thruster and joint-drive steps under a counting
//! global allocator that counts only the solving thread.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use auvms_actuation::Actuation;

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
    ALLOCATIONS.with(|c| c.get())
}

#[test]
fn solves_and_actuator_steps_allocate_nothing() {
    let mut file = Actuation::load("paper_8_vectored").unwrap().file;
    file.allocation.direction_keeping = true;
    let text = toml::to_string(&file).unwrap();
    let vehicle = Actuation::from_toml_str(&text, std::path::Path::new("keeping.toml")).unwrap();
    let mut allocator = vehicle.allocator();
    let mut thrusters = vehicle.thruster_states(1e-3);
    let mut joints = vehicle.joint_drives(1e-3);
    let before = allocations();
    let mut saturated = 0;
    for k in 0..10_000u32 {
        if k == 5_000 {
            allocator.set_efficiency(3, 0.0);
        }
        let t = f64::from(k) * 1e-3;
        let demand = std::array::from_fn(|i| 1500.0 * (3.0 * t + i as f64).sin());
        let allocation = allocator.solve(&demand);
        saturated += u32::from(allocation.saturated);
        for (i, state) in thrusters.iter_mut().enumerate() {
            let command = vehicle.thrusters[i].command_for(
                allocation.thrusts_n[i],
                allocator.efficiency(i),
                1e-3,
            );
            state.step(command);
        }
        for joint in joints.iter_mut() {
            joint.step(100.0 * t.sin());
        }
    }
    assert_eq!(allocations() - before, 0);
    assert!(saturated > 100, "{saturated}");
}
