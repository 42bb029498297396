//! The plant's sensors: what becomes of the true state before the controller sees it.
//!
//! A crate of its own, below `auvms-plant`, because two places build the state message and
//! both must measure the same way: the plant process (over the simulator, and over the loopback
//! stub, which builds without `plant-sim`) and the in-process runner. `plant-sim` is physics
//! only and optional in the plant, and the scenario crate holds data, not behaviour; so the
//! model sits here, knowing only the scenario's [`SensorSpec`].
//!
//! Per channel `i` and tick `k` (period `h`):
//!
//! ```text
//! bias_i  += bias_walk_std_i sqrt(h) N(0, 1)                      every tick
//! sample:  if k is on channel i's grid (every round(1 / (rate_hz_i h)) ticks; every tick
//!          for 0 or a rate at or above the loop's) and k is in none of its dropouts:
//!            q_i  = quantize(q_true_i + bias_i + noise_std_i N(0, 1), quantization_i)
//!            qd_i = qd_true_i + rate_noise_std_i N(0, 1)            (0 when not measured)
//!            fresh
//!          otherwise the last sample is held, not fresh
//! publish: the sample of tick k - latency_ticks_i (of tick 0 before that, fresh only at k = 0)
//! ```
//!
//! Tick 0 is always a sample, so the controller starts from a measurement. Each channel draws
//! from its own stream of the scenario's seed (`auvms_scenario::random`), and draws the same
//! deviates whatever its standard deviations are, so suites that differ in noise levels see the
//! same noise sequences, scaled. Without a `[sensors]` section the model is the identity
//! ([`SensorModel::perfect`]): measured equals true bit for bit, every channel fresh every tick.
//!
//! After construction nothing allocates: the delay line is a ring sized from the longest latency,
//! the dropouts are tick intervals computed once.

use auvms_reference::{ALL_FRESH, CHANNELS};
use auvms_scenario::random::{self, Stream};
use auvms_scenario::SensorSpec;
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

/// What the sensors report at one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measured {
    /// Measured `q` (m, rad).
    pub q: [f64; CHANNELS],
    /// Measured `q'` (m/s, rad/s); zero when `rates_measured` is false.
    pub qd: [f64; CHANNELS],
    /// Bit `i` set when channel `i` is a new sample.
    pub fresh_mask: u32,
    /// Whether `qd` is a measurement at all.
    pub rates_measured: bool,
}

impl Measured {
    /// Perfect sensing of `q`, `qd`.
    pub fn perfect(q: &[f64; CHANNELS], qd: &[f64; CHANNELS]) -> Self {
        Self {
            q: *q,
            qd: *qd,
            fresh_mask: ALL_FRESH,
            rates_measured: true,
        }
    }
}

/// One channel's sensor.
#[derive(Debug, Clone, PartialEq)]
struct ChannelSensor {
    rng: Xoshiro256PlusPlus,
    noise_std: f64,
    /// `bias_walk_std sqrt(h)`: the bias's step per tick.
    bias_step_std: f64,
    quantization: f64,
    rate_noise_std: f64,
    /// A sample every this many ticks (at least 1).
    interval_ticks: u64,
    latency_ticks: u64,
    bias: f64,
    held_q: f64,
    held_qd: f64,
}

impl ChannelSensor {
    fn sample(&mut self, q_true: f64, qd_true: f64, rates_measured: bool) {
        let noise: f64 = StandardNormal.sample(&mut self.rng);
        let rate_noise: f64 = StandardNormal.sample(&mut self.rng);
        let q = q_true + self.bias + self.noise_std * noise;
        self.held_q = if self.quantization > 0.0 {
            self.quantization * (q / self.quantization).round()
        } else {
            q
        };
        self.held_qd = if rates_measured {
            qd_true + self.rate_noise_std * rate_noise
        } else {
            0.0
        };
    }
}

/// One tick's samples, as the delay line holds them.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Slot {
    q: [f64; CHANNELS],
    qd: [f64; CHANNELS],
    fresh_mask: u32,
}

/// A dropout in ticks: channel `channel` is not sampled for `start <= k < end`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct DropoutTicks {
    channel: usize,
    start: u64,
    end: u64,
}

/// The sensors of a `[sensors]` section.
#[derive(Debug, Clone, PartialEq)]
struct Suite {
    channels: [ChannelSensor; CHANNELS],
    rates_measured: bool,
    dropouts: Vec<DropoutTicks>,
    /// The delay line: slot `k % len` holds tick `k`'s samples.
    ring: Vec<Slot>,
}

/// The sensor model of one run: perfect, or a suite.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorModel {
    suite: Option<Suite>,
}

impl SensorModel {
    /// Perfect sensing: [`SensorModel::measure`] returns the true state.
    pub fn perfect() -> Self {
        Self { suite: None }
    }

    /// The sensors of `spec` (perfect when `None`) on a loop of period `period_ns`, seeded from
    /// the scenario's `seed`. `spec` must have passed [`SensorSpec::validate`]; allocates the
    /// delay line. The period is taken in whole ns, as the state message carries time, so that
    /// the plant process and the in-process runner derive the same `h` to the last bit.
    pub fn new(spec: Option<&SensorSpec>, seed: u64, period_ns: u64) -> Self {
        let Some(spec) = spec else {
            return Self::perfect();
        };
        let period_s = period_ns.max(1) as f64 * 1e-9;
        let loop_rate_hz = 1.0 / period_s;
        let channels = std::array::from_fn(|i| {
            let rate = spec.rate_hz[i];
            let interval_ticks = if rate <= 0.0 || rate >= loop_rate_hz {
                1
            } else {
                ((loop_rate_hz / rate).round() as u64).max(1)
            };
            ChannelSensor {
                rng: random::stream(seed, Stream::Sensor(i)),
                noise_std: spec.noise_std[i],
                bias_step_std: spec.bias_walk_std[i] * period_s.sqrt(),
                quantization: spec.quantization[i],
                rate_noise_std: spec.rate_noise_std[i],
                interval_ticks,
                latency_ticks: u64::from(spec.latency_ticks[i]),
                bias: 0.0,
                held_q: 0.0,
                held_qd: 0.0,
            }
        });
        let ticks = |s: f64| (s / period_s).round().max(0.0) as u64;
        let dropouts = spec
            .dropouts
            .iter()
            .map(|d| DropoutTicks {
                channel: d.channel,
                start: ticks(d.start_s),
                end: ticks(d.start_s + d.duration_s),
            })
            .collect();
        let empty = Slot {
            q: [0.0; CHANNELS],
            qd: [0.0; CHANNELS],
            fresh_mask: 0,
        };
        Self {
            suite: Some(Suite {
                channels,
                rates_measured: spec.rates_measured,
                dropouts,
                ring: vec![empty; spec.max_latency_ticks() as usize + 1],
            }),
        }
    }

    /// Whether this is perfect sensing.
    pub fn is_perfect(&self) -> bool {
        self.suite.is_none()
    }

    /// Whether the states carry measured rates.
    pub fn rates_measured(&self) -> bool {
        self.suite.as_ref().is_none_or(|s| s.rates_measured)
    }

    /// What the sensors report at tick `seq` of the true state `q_true`, `qd_true`. Call once
    /// per tick, `seq` = 0, 1, 2, ... (the state's sequence number). No allocation, no panic.
    pub fn measure(
        &mut self,
        seq: u64,
        q_true: &[f64; CHANNELS],
        qd_true: &[f64; CHANNELS],
    ) -> Measured {
        let Some(suite) = self.suite.as_mut() else {
            return Measured::perfect(q_true, qd_true);
        };
        let len = suite.ring.len() as u64;
        let mut slot = Slot {
            q: [0.0; CHANNELS],
            qd: [0.0; CHANNELS],
            fresh_mask: 0,
        };
        for (i, sensor) in suite.channels.iter_mut().enumerate() {
            let bias_step: f64 = StandardNormal.sample(&mut sensor.rng);
            sensor.bias += sensor.bias_step_std * bias_step;
            let on_grid = seq.is_multiple_of(sensor.interval_ticks);
            let dropped = suite
                .dropouts
                .iter()
                .any(|d| d.channel == i && (d.start..d.end).contains(&seq));
            if seq == 0 || (on_grid && !dropped) {
                sensor.sample(q_true[i], qd_true[i], suite.rates_measured);
                slot.fresh_mask |= 1 << i;
            }
            slot.q[i] = sensor.held_q;
            slot.qd[i] = sensor.held_qd;
        }
        // `len` is at least 1 (the ring holds the longest latency plus one).
        let index = |k: u64| (k % len.max(1)) as usize;
        if let Some(entry) = suite.ring.get_mut(index(seq)) {
            *entry = slot;
        }
        let mut out = Measured {
            q: [0.0; CHANNELS],
            qd: [0.0; CHANNELS],
            fresh_mask: 0,
            rates_measured: suite.rates_measured,
        };
        for (i, sensor) in suite.channels.iter().enumerate() {
            let latency = sensor.latency_ticks;
            let (from, fresh_ok) = if seq >= latency {
                (seq - latency, true)
            } else {
                (0, seq == 0)
            };
            let Some(old) = suite.ring.get(index(from)) else {
                continue;
            };
            out.q[i] = old.q[i];
            out.qd[i] = old.qd[i];
            if fresh_ok && old.fresh_mask & (1 << i) != 0 {
                out.fresh_mask |= 1 << i;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use auvms_scenario::Dropout;

    const H_S: f64 = 1e-3;
    const H_NS: u64 = 1_000_000;

    fn truth(k: u64) -> ([f64; CHANNELS], [f64; CHANNELS]) {
        let t = k as f64 * H_S;
        (
            std::array::from_fn(|i| (i as f64 + 1.0) * 0.1 * t + 0.01 * i as f64),
            std::array::from_fn(|i| (i as f64 + 1.0) * 0.1),
        )
    }

    fn run(spec: &SensorSpec, seed: u64, ticks: u64) -> Vec<Measured> {
        let mut model = SensorModel::new(Some(spec), seed, H_NS);
        (0..ticks)
            .map(|k| {
                let (q, qd) = truth(k);
                model.measure(k, &q, &qd)
            })
            .collect()
    }

    #[test]
    fn without_a_section_the_measurement_is_the_truth_bit_for_bit() {
        let mut model = SensorModel::new(None, 5, H_NS);
        assert!(model.is_perfect());
        for k in 0..100 {
            let (q, qd) = truth(k);
            let m = model.measure(k, &q, &qd);
            assert_eq!(m.q.map(f64::to_bits), q.map(f64::to_bits));
            assert_eq!(m.qd.map(f64::to_bits), qd.map(f64::to_bits));
            assert_eq!(m.fresh_mask, ALL_FRESH);
            assert!(m.rates_measured);
        }
    }

    #[test]
    fn an_ideal_section_measures_the_truth_every_tick() {
        let out = run(&SensorSpec::default(), 3, 50);
        for (k, m) in out.iter().enumerate() {
            let (q, qd) = truth(k as u64);
            assert_eq!(m.q, q);
            assert_eq!(m.qd, qd);
            assert_eq!(m.fresh_mask, ALL_FRESH);
        }
    }

    #[test]
    fn quantization_rounds_to_the_nearest_step() {
        const STEP: f64 = 0.004;
        let mut spec = SensorSpec::default();
        spec.quantization[6] = STEP;
        let out = run(&spec, 1, 200);
        for (k, m) in out.iter().enumerate() {
            let (q, _) = truth(k as u64);
            let steps = m.q[6] / STEP;
            assert!(
                (steps - steps.round()).abs() < 1e-9,
                "{} not on the grid",
                m.q[6]
            );
            assert!((m.q[6] - q[6]).abs() <= 0.5 * STEP + 1e-12);
            // The other channels are untouched.
            assert_eq!(m.q[5], q[5]);
        }
    }

    #[test]
    fn a_slow_sensor_holds_its_sample_between_updates() {
        let mut spec = SensorSpec::default();
        spec.rate_hz[0] = 4.0; // every 250 ticks at 1 kHz
        let out = run(&spec, 1, 1000);
        for (k, m) in out.iter().enumerate() {
            let sampled_at = (k as u64 / 250) * 250;
            assert_eq!(m.q[0], truth(sampled_at).0[0], "tick {k}");
            assert_eq!(m.qd[0], truth(sampled_at).1[0], "tick {k}");
            assert_eq!(m.fresh_mask & 1 != 0, k % 250 == 0, "tick {k}");
            assert_eq!(m.fresh_mask & !1, ALL_FRESH & !1);
        }
    }

    #[test]
    fn a_latency_publishes_the_sample_of_that_many_ticks_ago() {
        const LATENCY: u32 = 7;
        let mut spec = SensorSpec::default();
        spec.latency_ticks[2] = LATENCY;
        spec.rate_hz[2] = 100.0; // every 10 ticks
        let out = run(&spec, 1, 300);
        for (k, m) in out.iter().enumerate() {
            let k = k as u64;
            let measured_at = k.saturating_sub(u64::from(LATENCY));
            let sampled_at = (measured_at / 10) * 10;
            assert_eq!(m.q[2], truth(sampled_at).0[2], "tick {k}");
            let fresh = if k < u64::from(LATENCY) {
                k == 0
            } else {
                measured_at % 10 == 0
            };
            assert_eq!(m.fresh_mask & (1 << 2) != 0, fresh, "tick {k}");
        }
    }

    #[test]
    fn a_dropout_holds_the_channel_and_clears_its_fresh_bit() {
        let mut spec = SensorSpec::default();
        spec.dropouts.push(Dropout {
            channel: 4,
            start_s: 0.1,
            duration_s: 0.05,
        });
        let out = run(&spec, 1, 300);
        for (k, m) in out.iter().enumerate() {
            let dropped = (100..150).contains(&k);
            assert_eq!(m.fresh_mask & (1 << 4) == 0, dropped, "tick {k}");
            let expected_at = if dropped { 99 } else { k as u64 };
            assert_eq!(m.q[4], truth(expected_at).0[4], "tick {k}");
            assert_eq!(m.fresh_mask | (1 << 4), ALL_FRESH);
        }
    }

    #[test]
    fn noise_has_the_configured_spread_and_the_seed_fixes_it() {
        const STD: f64 = 0.05;
        let mut spec = SensorSpec {
            noise_std: [STD; CHANNELS],
            ..SensorSpec::default()
        };
        spec.rate_noise_std[1] = 0.2;
        const N: u64 = 20_000;
        let a = run(&spec, 11, N);
        let b = run(&spec, 11, N);
        let c = run(&spec, 12, N);
        assert_eq!(a, b, "the same seed gives the same measurements");
        assert_ne!(a, c, "another seed gives other measurements");
        for i in 0..CHANNELS {
            let errors: Vec<f64> = a
                .iter()
                .enumerate()
                .map(|(k, m)| m.q[i] - truth(k as u64).0[i])
                .collect();
            let mean = errors.iter().sum::<f64>() / N as f64;
            let std = (errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / N as f64).sqrt();
            assert!((std - STD).abs() < 0.03 * STD, "channel {i}: std {std}");
            assert!(
                mean.abs() < 4.0 * STD / (N as f64).sqrt(),
                "channel {i}: mean {mean}"
            );
        }
        let rate_errors: Vec<f64> = a
            .iter()
            .enumerate()
            .map(|(k, m)| m.qd[1] - truth(k as u64).1[1])
            .collect();
        let rate_std = (rate_errors.iter().map(|e| e * e).sum::<f64>() / N as f64).sqrt();
        assert!((rate_std - 0.2).abs() < 0.03 * 0.2, "rate std {rate_std}");
        // The channels' streams are independent: the noise of x is not that of y.
        assert_ne!(a[5].q[0] - truth(5).0[0], a[5].q[1] - truth(5).0[1]);
    }

    #[test]
    fn the_bias_walks_with_the_configured_diffusion() {
        // Var(bias(T)) = bias_walk_std^2 T; over many channels' worth of seeds, the spread of
        // the bias after T matches.
        const WALK: f64 = 0.01;
        const TICKS: u64 = 4000; // T = 4 s
        let spec = SensorSpec {
            bias_walk_std: [WALK; CHANNELS],
            ..SensorSpec::default()
        };
        let mut finals = Vec::new();
        for seed in 0..60 {
            let out = run(&spec, seed, TICKS);
            let last = out[TICKS as usize - 1];
            let (q, _) = truth(TICKS - 1);
            finals.extend((0..CHANNELS).map(|i| last.q[i] - q[i]));
        }
        let n = finals.len() as f64;
        let std = (finals.iter().map(|e| e * e).sum::<f64>() / n).sqrt();
        let expected = WALK * (TICKS as f64 * H_S).sqrt();
        assert!(
            (std - expected).abs() < 0.1 * expected,
            "bias spread {std}, expected {expected}"
        );
    }

    #[test]
    fn unmeasured_rates_are_zero_and_say_so() {
        let spec = SensorSpec {
            rates_measured: false,
            ..SensorSpec::default()
        };
        let out = run(&spec, 1, 10);
        assert!(out
            .iter()
            .all(|m| !m.rates_measured && m.qd == [0.0; CHANNELS]));
        assert!(!SensorModel::new(Some(&spec), 1, H_NS).rates_measured());
    }

    #[test]
    fn the_suites_of_a_family_share_their_noise_sequence() {
        let mut low = SensorSpec::default();
        low.noise_std[3] = 0.001;
        let mut high = low.clone();
        high.noise_std[3] = 0.004;
        let (a, b) = (run(&low, 9, 100), run(&high, 9, 100));
        for (k, (a, b)) in a.iter().zip(&b).enumerate() {
            let q = truth(k as u64).0[3];
            assert!(((b.q[3] - q) - 4.0 * (a.q[3] - q)).abs() < 1e-12);
        }
    }
}
