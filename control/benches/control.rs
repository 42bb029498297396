//! Per-tick cost of the control laws: the nine-channel step of every controller and the fuzzy
//! tuner alone. Targets on the 2-core VM: FSMADRC step under 1 us, tuner under 100 ns per
//! channel.
//!
//! Each benchmark runs twice: `wall/...` with criterion's wall clock, and `cpu/...` with the
//! thread's CPU time (`CLOCK_THREAD_CPUTIME_ID`), which leaves out the time the thread waits
//! for a core while other jobs load this shared 2-core VM.
//!
//! Inputs cycle through a recorded set of measurements with errors spread across the tuner's
//! range, so the tuner's bandwidth (and with it the observer gains) changes on most ticks, as
//! in a transient, rather than settling into the cheap steady case.

use std::hint::black_box;

use auvms_control::reference::ReferenceSample;
use auvms_control::CHANNELS;
use auvms_control::{
    AnyController, Controller, ControllerConfig, ControllerKind, FuzzyTuner, Measurement,
};
use criterion::measurement::{Measurement as CriterionMeasurement, ValueFormatter, WallTime};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

const LIMITS: [f64; CHANNELS] = [
    1000.0, 1000.0, 1000.0, 300.0, 300.0, 300.0, 150.0, 150.0, 150.0,
];
const SAMPLES: usize = 1024;

/// Measurements around a zero reference with errors up to the tuner's range.
fn inputs() -> Vec<Measurement> {
    (0..SAMPLES)
        .map(|k| {
            let t = k as f64 * 1e-3;
            Measurement::next(
                std::array::from_fn(|i| 0.3 * (7.0 * t + i as f64).sin()),
                std::array::from_fn(|i| 2.1 * (7.0 * t + i as f64).cos()),
            )
        })
        .collect()
}

fn bench_steps<M: CriterionMeasurement>(c: &mut Criterion<M>, clock: &str) {
    let measurements = inputs();
    let reference = ReferenceSample::default();
    let mut group = c.benchmark_group(format!("{clock}/nine_channel_step"));
    for kind in ControllerKind::ALL {
        let config = ControllerConfig::default_for(kind);
        let mut controller =
            AnyController::from_config(&config, &LIMITS).expect("shipped config builds");
        controller.reset(&measurements[0], &[0.0; CHANNELS]);
        let mut applied = [0.0; CHANNELS];
        let mut k = 0usize;
        group.bench_function(kind.name(), |b| {
            b.iter(|| {
                k = (k + 1) % SAMPLES;
                if let Ok(out) =
                    controller.step(black_box(&measurements[k]), black_box(&reference), &applied)
                {
                    applied = out.u;
                }
                black_box(&applied);
            })
        });
    }
    group.finish();
}

fn bench_tuner<M: CriterionMeasurement>(c: &mut Criterion<M>, clock: &str) {
    let tuner = FuzzyTuner::default();
    let inputs: Vec<(f64, f64)> = (0..SAMPLES)
        .map(|k| {
            let x = k as f64 / SAMPLES as f64;
            (0.35 * (17.0 * x).sin(), 3.5 * (29.0 * x).cos())
        })
        .collect();
    let mut group = c.benchmark_group(format!("{clock}/fuzzy_tuner"));
    let mut k = 0usize;
    group.bench_function("one_channel_exact", |b| {
        b.iter(|| {
            k = (k + 1) % SAMPLES;
            let (e, e_dot) = inputs[k];
            black_box(tuner.tune(black_box(e), black_box(e_dot)))
        })
    });
    group.bench_function("one_channel_sampled_1001_points", |b| {
        b.iter(|| {
            k = (k + 1) % SAMPLES;
            let (e, e_dot) = inputs[k];
            black_box(tuner.tune_sampled(black_box(e), black_box(e_dot), 1001))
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

impl CriterionMeasurement for ThreadCpuTime {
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

fn wall(c: &mut Criterion<WallTime>) {
    bench_steps(c, "wall");
    bench_tuner(c, "wall");
}

fn cpu(c: &mut Criterion<ThreadCpuTime>) {
    bench_steps(c, "cpu");
    bench_tuner(c, "cpu");
}

criterion_group!(wall_clock, wall);
criterion_group! {
    name = cpu_clock;
    config = Criterion::default().with_measurement(ThreadCpuTime);
    targets = cpu
}
criterion_main!(wall_clock, cpu_clock);
