//! The real-time path allocates nothing: 10,000 closed-loop steps of every controller under a
//! counting global allocator that counts only the stepping thread (the harness's own threads
//! allocate as they please), each test in its own count; every controller with perfect sensing
//! and under a sensor suite.

mod control_support;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use auvms_control::reference::ReferenceSample;
use auvms_control::sensing::{Sensing, SensingPolicy, SensorInfo};
use auvms_control::CHANNELS;
use auvms_control::{AnyController, Controller, ControllerConfig, ControllerKind};
use control_support::{DoubleIntegrator, H};

struct CountingAllocator;

// Per thread, like the flag: the tests run in parallel, and one test's allocations must not
// show in another's count.
thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn allocations() -> usize {
    ALLOCATIONS.with(|a| a.get())
}

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

fn count() {
    if COUNTING.with(|c| c.get()) {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
    }
}

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `alloc` above with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: as for `alloc` and `dealloc`.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

const STEPS: usize = 10_000;
const LIMITS: [f64; CHANNELS] = [
    1000.0, 1000.0, 1000.0, 300.0, 300.0, 300.0, 150.0, 150.0, 150.0,
];

#[test]
fn ten_thousand_steps_of_every_controller_allocate_nothing() {
    // The counter does count.
    let before = allocations();
    COUNTING.with(|c| c.set(true));
    let probe = std::hint::black_box(vec![0u8; 16]);
    COUNTING.with(|c| c.set(false));
    assert!(allocations() > before);
    drop(probe);

    // Perfect sensing, and the stub's own exact, undelayed samples declared as a sensor suite
    // with quantization: the Kalman correction and the command budget run, on a loop the
    // baselines' gains still hold on this stub.
    let suite = Sensing {
        info: SensorInfo {
            noise_std: [0.0; CHANNELS],
            quantization: [1e-6; CHANNELS],
            sample_interval_s: [H; CHANNELS],
            rate_noise_std: [0.0; CHANNELS],
            rates_measured: true,
            latency_s: [0.0; CHANNELS],
        },
        policy: SensingPolicy::default(),
        acceleration_cost: None,
    };
    for (kind, sensing) in ControllerKind::ALL
        .into_iter()
        .flat_map(|kind| [(kind, None), (kind, Some(&suite))])
    {
        let config = ControllerConfig::default_for(kind);
        let mut controller = match sensing {
            Some(sensing) => AnyController::for_sensors(&config, &LIMITS, sensing),
            None => AnyController::from_config(&config, &LIMITS),
        }
        .expect("shipped config");
        let mut plant = DoubleIntegrator::at_rest(config.b0, [0.0; CHANNELS], LIMITS);
        let mut applied = [0.0; CHANNELS];
        let mut refused = 0usize;
        let mut first = None;

        let before = allocations();
        controller.reset(&plant.measure(), &applied);
        COUNTING.with(|c| c.set(true));
        for k in 0..STEPS {
            // A moving reference with large swings, so the tuner, the limits and the
            // anti-windup all see work; a NaN every 1000 ticks exercises the refusal path.
            let t = k as f64 * H;
            let phase = 2.0 * std::f64::consts::PI * 0.5 * t;
            let reference = ReferenceSample {
                pos: [0.4 * phase.sin(); CHANNELS],
                vel: [0.4 * std::f64::consts::PI * phase.cos(); CHANNELS],
                acc: [0.0; CHANNELS],
            };
            let mut measurement = plant.measure();
            if k % 1000 == 999 {
                measurement.q[k % CHANNELS] = f64::NAN;
            }
            match controller.step(&measurement, &reference, &applied) {
                Ok(out) => applied = plant.advance(&out.u, &[0.3; CHANNELS]),
                Err(e) => {
                    // The first refusal the injected NaNs do not explain, for the message.
                    if k % 1000 != 999 && first.is_none() {
                        first = Some((k, e));
                    }
                    refused += 1
                }
            }
        }
        COUNTING.with(|c| c.set(false));
        let allocations = allocations() - before;

        assert_eq!(
            allocations,
            0,
            "{kind} (sensor suite: {}): {allocations} allocations in {STEPS} steps",
            sensing.is_some()
        );
        assert_eq!(
            refused,
            STEPS / 1000,
            "{kind} (sensor suite: {}): first refusal not of an injected NaN {first:?}",
            sensing.is_some()
        );
    }
}

#[test]
fn the_nominal_models_input_gains_and_coupling_allocate_nothing() {
    use auvms_control::{HeldPayload, InputGainModel};
    let held = HeldPayload {
        mass_kg: 3.25,
        density_kg_m3: 2700.0,
        attach_s: 0.5,
        detach_s: 1.0,
    };
    let q0 = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.5, 0.35];
    let mut model = InputGainModel::new(&auvms_model::default_model(), &[held], &q0);
    let mut sum = 0.0;
    let before = allocations();
    COUNTING.with(|c| c.set(true));
    for k in 0..2_000 {
        let t = k as f64 * H;
        let mut q = q0;
        q[7] += 0.3 * t.sin();
        if k % 500 == 499 {
            q[8] = f64::NAN;
        }
        sum += model.gains(&q, t)[8];
        sum += model.coupling(&q, t).map_or(0.0, |c| c.m_inv[8][8]);
    }
    COUNTING.with(|c| c.set(false));
    let allocations = allocations() - before;
    assert!(sum.is_finite() && sum > 0.0);
    assert_eq!(allocations, 0, "{allocations} allocations in 2,000 ticks");
}
