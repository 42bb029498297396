//! The controller's steady-state loop makes no heap allocation: the daemon's loop runs on a
//! thread of this test, under the daemon's own global allocator wrapped around a counting
//! system allocator, against the real plant process in lockstep; the heap allocations of that
//! thread are counted between two ticks 10,000 apart.
//!
//! iceoryx2 0.10 boxes a small sample state for every loan; the daemon's
//! `RecyclingAllocator` serves those from the loop thread's free list, so none reaches the
//! heap. Without it this test counts two heap allocations per tick (docs/timing.md).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use auvms_daemon::config::DaemonConfig;
use auvms_daemon::rt::control_loop::{self, ServeOptions, TickObserver};
use auvms_runtime::alloc::RecyclingAllocator;
use auvms_runtime::LoopMode;
use auvms_tests::{binary, unique_prefix, ChildGuard, ScratchDir};

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn count_one() {
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

fn allocations_on_this_thread() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

/// Counts every heap allocation per thread, then defers to the system allocator.
struct CountingSystem;

// SAFETY: every call is forwarded unchanged to `System`.
unsafe impl GlobalAlloc for CountingSystem {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_one();
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count_one();
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_one();
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: RecyclingAllocator<CountingSystem> = RecyclingAllocator::new(CountingSystem);

/// Past start-up: the first second of the run.
const FIRST_COUNTED_TICK: u64 = 1_000;
const COUNTED_TICKS: u64 = 10_000;

#[derive(Default)]
struct AllocationProbe {
    at_first: Option<u64>,
    at_last: Option<u64>,
}

impl TickObserver for AllocationProbe {
    fn on_tick(&mut self, _run_id: u64, tick: u64) {
        if tick == FIRST_COUNTED_TICK {
            self.at_first = Some(allocations_on_this_thread());
        } else if tick == FIRST_COUNTED_TICK + COUNTED_TICKS {
            self.at_last = Some(allocations_on_this_thread());
        }
    }
}

#[test]
fn the_controller_loop_makes_no_heap_allocation_over_10_000_steady_state_ticks() {
    let prefix = unique_prefix("no-alloc");
    let dir = ScratchDir::new("no-alloc");
    let mut config = DaemonConfig {
        mode: LoopMode::Lockstep,
        service_prefix: prefix.clone(),
        output_dir: dir.path().join("timing"),
        ..DaemonConfig::default()
    };
    // This is the test harness's process: leave its scheduling alone.
    config.rt.fifo_priority = 0;
    config.rt.lock_memory = false;
    // The shortest timing interval: the counted ticks cross many interval hand-overs to the
    // file writer thread (and, when it falls behind, intervals that run on).
    config.timing.interval_s = 0.01;

    let controller = std::thread::spawn(move || {
        let stop = AtomicBool::new(false);
        let options = ServeOptions {
            require_rt: false,
            max_runs: Some(1),
            ..ServeOptions::default()
        };
        let mut probe = AllocationProbe::default();
        control_loop::serve(&config, &options, &stop, &mut probe, |_| {}).expect("serve");
        probe
    });
    std::thread::sleep(Duration::from_millis(300));
    let mut plant = ChildGuard::spawn(
        &binary("auvms-plant"),
        &[
            "serve",
            "--mode",
            "lockstep",
            "--prefix",
            &prefix,
            "--scenario",
            "task1",
        ],
        &dir.path().join("plant.log"),
    );
    assert!(
        plant.wait_exit(Duration::from_secs(60)).success(),
        "{}",
        plant.stderr()
    );
    let probe = controller.join().expect("the loop thread");

    let (Some(first), Some(last)) = (probe.at_first, probe.at_last) else {
        panic!(
            "the run did not reach tick {}",
            FIRST_COUNTED_TICK + COUNTED_TICKS
        );
    };
    assert_eq!(
        last - first,
        0,
        "heap allocations between ticks {FIRST_COUNTED_TICK} and {}",
        FIRST_COUNTED_TICK + COUNTED_TICKS
    );
}
