//! Per-tick cost of the allocator on the paper's eight-thruster vehicle (target: p50 at most
//! 2 us on the 2-core VM): demands that cycle through attainable and saturated ones, so the
//! warm start and the active set change as in a transient.

use std::hint::black_box;

use auvms_actuation::{Actuation, Wrench};
use criterion::{criterion_group, criterion_main, Criterion};

const SAMPLES: usize = 1024;

/// Demands sweeping every axis up to 1.5 times the scenarios' limits.
fn demands() -> Vec<Wrench> {
    let limits = [1000.0, 1000.0, 1000.0, 300.0, 300.0, 300.0];
    (0..SAMPLES)
        .map(|k| {
            let t = k as f64 * 1e-3;
            std::array::from_fn(|i| 1.5 * limits[i] * (7.0 * t + i as f64).sin())
        })
        .collect()
}

fn allocate(c: &mut Criterion) {
    let vehicle = Actuation::load("paper_8_vectored").expect("the built-in preset");
    let demands = demands();
    let mut allocator = vehicle.allocator();
    let mut k = 0;
    c.bench_function("allocate/paper_8_vectored", |b| {
        b.iter(|| {
            k = (k + 1) % SAMPLES;
            black_box(allocator.solve(black_box(&demands[k])))
        })
    });
}

criterion_group!(benches, allocate);
criterion_main!(benches);
