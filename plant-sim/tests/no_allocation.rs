//! A plant step allocates nothing: the hot path runs on the stack.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Counts the allocations of the threads that ask for it (the test harness's own threads
/// allocate as they please).
struct CountingAllocator;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(|c| c.get()) {
            ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn stepping_through_task_one_allocates_nothing() {
    // Task I has everything: gusts, a payload picked up and dropped, the arm moving.
    let scenario = auvms_scenario::load_scenario("task1").unwrap();
    let mut sim = plant_sim::Simulator::new(&plant_sim::default_model(), &scenario).unwrap();
    let u = [5.0, -3.0, 2.0, 0.1, -0.1, 0.2, 0.3, -0.2, 0.1];
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    COUNTING.with(|c| c.set(true));
    for _ in 0..12_000 {
        sim.step(&u);
    }
    COUNTING.with(|c| c.set(false));
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(!sim.snapshot().payload_attached && sim.time_s() > 10.0);
    assert_eq!(after - before, 0, "allocations during 12,000 steps");
}
