//! One 1 ms plant step (default sub-steps) and a 15 s open-loop run.
//!
//! `cargo bench -p plant-sim --bench step`
//!
//! The step runs twice: with criterion's wall clock, and as `cpu/...` with the thread's CPU
//! time (`CLOCK_THREAD_CPUTIME_ID`), which leaves out the time the thread waits for a core
//! while other jobs load this shared 2-core VM.

use criterion::measurement::{Measurement, ValueFormatter};
use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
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
    step_with(c, "plant step (1 ms, default sub-steps)");
}

fn one_step_cpu(c: &mut Criterion<ThreadCpuTime>) {
    step_with(c, "cpu/plant step (1 ms, default sub-steps)");
}

fn step_with<M: Measurement + 'static>(c: &mut Criterion<M>, name: &str) {
    let mut sim = busy_simulator();
    let start = sim.clone();
    let mut n = 0u32;
    c.bench_function(name, |b| {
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

/// The calling thread's CPU time, ns.
pub struct ThreadCpuTime;

fn thread_cpu_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid out-pointer; this clock exists on every Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

impl Measurement for ThreadCpuTime {
    type Intermediate = u64;
    type Value = u64;

    fn start(&self) -> u64 {
        thread_cpu_ns()
    }
    fn end(&self, start: u64) -> u64 {
        thread_cpu_ns() - start
    }
    fn add(&self, a: &u64, b: &u64) -> u64 {
        a + b
    }
    fn zero(&self) -> u64 {
        0
    }
    fn to_f64(&self, value: &u64) -> f64 {
        *value as f64
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        &Nanoseconds
    }
}

/// Formats CPU time like criterion formats wall time.
struct Nanoseconds;

impl ValueFormatter for Nanoseconds {
    fn scale_values(&self, typical_ns: f64, values: &mut [f64]) -> &'static str {
        let (factor, unit) = if typical_ns < 1e3 {
            (1.0, "ns")
        } else if typical_ns < 1e6 {
            (1e-3, "us")
        } else {
            (1e-6, "ms")
        };
        values.iter_mut().for_each(|v| *v *= factor);
        unit
    }
    fn scale_throughputs(
        &self,
        _: f64,
        throughput: &Throughput,
        values: &mut [f64],
    ) -> &'static str {
        let per = match throughput {
            Throughput::Elements(n) | Throughput::Bytes(n) | Throughput::BytesDecimal(n) => {
                *n as f64
            }
        };
        values.iter_mut().for_each(|v| *v = per * 1e9 / *v);
        "elem/s"
    }
    fn scale_for_machines(&self, _: &mut [f64]) -> &'static str {
        "ns"
    }
}

criterion_group!(benches, one_step, open_loop_run);
criterion_group! {
    name = cpu_clock;
    config = Criterion::default().with_measurement(ThreadCpuTime);
    targets = one_step_cpu
}
criterion_main!(benches, cpu_clock);
