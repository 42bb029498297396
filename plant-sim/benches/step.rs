//! One 1 ms plant step (default sub-steps) and a 15 s open-loop run.
//!
//! `cargo bench -p plant-sim --bench step`

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use plant_sim::simulate::OpenLoopRun;
use plant_sim::Simulator;
use std::f64::consts::{FRAC_PI_3, FRAC_PI_6};

/// Task I's start, moving, in a current, with the payload held: every term of the model is
/// live (strip drag and lift, Coriolis, restoring, payload).
fn busy_simulator() -> Simulator {
    let mut scenario = auvms_scenario::load_scenario("task1").unwrap();
    scenario.initial.qd = [0.5, -0.3, 0.2, 0.1, -0.1, 0.2, 0.5, -0.4, 0.3];
    scenario.payload[0].attach_s = 0.0;
    Simulator::new(&plant_sim::default_model(), &scenario).unwrap()
}

const U: [f64; 9] = [30.0, -15.0, 10.0, 0.5, -0.5, 1.0, 0.4, -0.3, 0.1];

fn one_step(c: &mut Criterion) {
    let mut sim = busy_simulator();
    let start = sim.clone();
    let mut n = 0u32;
    c.bench_function("plant step (1 ms, default sub-steps)", |b| {
        b.iter(|| {
            // Stay near the start so every iteration sees the same kind of state.
            n += 1;
            if n.is_multiple_of(10_000) {
                sim = start.clone();
            }
            sim.step(black_box(&U));
            black_box(sim.snapshot().q[0])
        })
    });
}

fn open_loop_run(c: &mut Criterion) {
    let model = plant_sim::default_model();
    let run = OpenLoopRun {
        duration_s: 15.0,
        tau: U,
        current_speed_m_s: 0.4,
        current_heading_deg: 60.0,
        payload_mass_kg: Some(3.25),
        q0: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, FRAC_PI_3, FRAC_PI_6, 0.3491],
    };
    let mut group = c.benchmark_group("open loop");
    group.sample_size(10);
    group.bench_function("15 s run (15000 steps)", |b| {
        b.iter(|| {
            let mut last = 0.0;
            run.run(&model, |s| last = s.q[0]).unwrap();
            black_box(last)
        })
    });
    group.finish();
}

criterion_group!(benches, one_step, open_loop_run);
criterion_main!(benches);
