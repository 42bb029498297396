//! The other disturbance tau_o (eq. 9): sinusoids on their channel, band-limited noise with
//! the stationary standard deviation it was given, the same for the same seed.

use auvms_scenario::{BandLimitedNoise, DisturbanceSpec, Sinusoid};
use plant_sim::disturbance::OtherDisturbance;

const PERIOD_S: f64 = 1e-3;
const NOISE_STD: f64 = 4.0;
const BANDWIDTH_HZ: f64 = 5.0;

fn noisy() -> DisturbanceSpec {
    let mut std = [0.0; 9];
    std[4] = NOISE_STD;
    DisturbanceSpec {
        sinusoids: vec![Sinusoid {
            channel: 2,
            amplitude: 3.0,
            frequency_hz: 0.5,
            phase_rad: 0.25,
        }],
        noise: Some(BandLimitedNoise {
            std,
            bandwidth_hz: BANDWIDTH_HZ,
        }),
    }
}

#[test]
fn a_sinusoid_acts_on_its_own_channel_only() {
    let d = OtherDisturbance::new(&noisy(), PERIOD_S, 1);
    let t = 0.7;
    let tau = d.at(t);
    let expected = 3.0 * (std::f64::consts::TAU * 0.5 * t + 0.25).sin();
    assert!((tau[2] - expected).abs() < 1e-12);
    for i in [0, 1, 3, 5, 6, 7, 8] {
        assert_eq!(tau[i], 0.0, "channel {i}");
    }
}

#[test]
fn band_limited_noise_has_the_stationary_standard_deviation_it_was_given() {
    let mut d = OtherDisturbance::new(&noisy(), PERIOD_S, 5);
    let steps = 400_000; // 400 s, about 12,000 correlation times
    let (mut sum, mut sum_sq) = (0.0, 0.0);
    for _ in 0..steps {
        d.advance();
        let x = d.at(0.0)[4];
        sum += x;
        sum_sq += x * x;
    }
    let mean = sum / steps as f64;
    let std = (sum_sq / steps as f64 - mean * mean).sqrt();
    assert!(((std - NOISE_STD) / NOISE_STD).abs() < 0.05, "std {std}");
    assert!(mean.abs() < 0.1 * NOISE_STD, "mean {mean}");
}

#[test]
fn the_noise_is_the_same_for_the_same_seed() {
    let run = |seed| {
        let mut d = OtherDisturbance::new(&noisy(), PERIOD_S, seed);
        (0..1000)
            .map(|_| {
                d.advance();
                d.at(0.0)[4]
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(run(9), run(9));
    assert_ne!(run(9), run(10));
}
