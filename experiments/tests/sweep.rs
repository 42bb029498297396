//! The sweep's draws, their factors on the suite and the model, and the summaries of its results.

use auvms_eval::metrics;
use auvms_experiments::sweep::{samples, wins, wins_table, SensorFactors, Spread};
use ipc_types::CHANNELS;
use plant_sim::params::ModelParams;

#[test]
fn samples_stay_inside_their_ranges_and_cover_both_sides() {
    let s = samples(50, 7);
    assert_eq!(s[0].seed, 7);
    assert_eq!(s[49].seed, 56);
    let masses: Vec<f64> = s.iter().map(|x| x.payload_mass_factor).collect();
    assert!(masses.iter().all(|m| (0.5..=1.5).contains(m)));
    assert!(masses.iter().any(|&m| m < 0.75) && masses.iter().any(|&m| m > 1.25));
    for x in &s {
        assert!(x.b0_factor.iter().all(|b| (0.8..=1.2).contains(b)));
    }
}

#[test]
fn sensor_factors_stay_in_their_range_and_scale_the_suite() {
    let s = samples(40, 5);
    for x in &s {
        let f = x.sensors;
        assert!(
            (0.5..=2.0).contains(&f.noise) && (0.5..=2.0).contains(&f.rate),
            "{f:?}"
        );
    }
    assert!(s.iter().any(|x| x.sensors.noise < 0.8) && s.iter().any(|x| x.sensors.noise > 1.25));
    let suite = auvms_scenario::load_scenario("task1_sensors")
        .unwrap()
        .sensors
        .unwrap();
    let drawn = SensorFactors {
        noise: 2.0,
        rate: 0.5,
    }
    .apply(&suite);
    assert_eq!(drawn.noise_std[0], 2.0 * suite.noise_std[0]);
    assert_eq!(drawn.quantization[6], 2.0 * suite.quantization[6]);
    assert_eq!(drawn.rate_hz[0], 0.5 * suite.rate_hz[0]);
    assert_eq!(drawn.rate_hz[6], 0.0, "every tick stays every tick");
    assert_eq!(drawn.latency_ticks, suite.latency_ticks);
}

#[test]
fn p95_of_one_to_twenty_is_nineteen() {
    let values: Vec<f64> = (1..=20).map(f64::from).collect();
    let spread = Spread::of(&values);
    assert_eq!(spread.p95, 19.0);
    assert_eq!(spread.mean, 10.5);
}

#[test]
fn model_factors_stay_in_their_ranges_and_differ_between_draws() {
    let s = samples(40, 3);
    for x in &s {
        let m = &x.model;
        assert!((0.9..=1.1).contains(&m.vehicle_mass), "{m:?}");
        for f in m.link_mass.iter().chain(&[
            m.hull_drag,
            m.hull_linear_damping,
            m.roll_pitch_damping,
            m.roll_added_inertia,
            m.link_added_mass,
        ]) {
            assert!((0.8..=1.2).contains(f), "{m:?}");
        }
    }
    assert_ne!(s[0].model, s[1].model);
    assert_eq!(samples(40, 3), s, "the same draws every time");
    let low = s.iter().filter(|x| x.model.link_mass[1] < 0.9).count();
    let high = s.iter().filter(|x| x.model.link_mass[1] > 1.1).count();
    assert!(low > 0 && high > 0, "{low} low, {high} high");
}

#[test]
fn applied_factors_scale_the_plants_model() {
    let nominal = plant_sim::default_model();
    let mut factors = samples(1, 1)[0].model;
    factors.vehicle_mass = 1.1;
    factors.link_mass = [0.8, 1.0, 1.2];
    factors.hull_linear_damping = 2.0;
    let m = factors.apply(&nominal);
    assert!((m.vehicle.mass_kg / nominal.vehicle.mass_kg - 1.1).abs() < 1e-12);
    assert!(
        (m.vehicle.inertia_kg_m2[2][2] / nominal.vehicle.inertia_kg_m2[2][2] - 1.1).abs() < 1e-12
    );
    assert!((m.arm.links[0].mass_kg / nominal.arm.links[0].mass_kg - 0.8).abs() < 1e-12);
    assert!((m.arm.links[2].mass_kg / nominal.arm.links[2].mass_kg - 1.2).abs() < 1e-12);
    let t = |p: &ModelParams| p.vehicle.linear_damping_time_constants_s[0];
    assert!((t(&nominal) / t(&m) - 2.0).abs() < 1e-12);
}

#[test]
fn wins_count_strictly_better_draws_and_divergences_of_the_other() {
    let with_cost = |c: f64| {
        let trace = auvms_eval::trace::Trace::new("t", vec![auvms_eval::trace::blank_telemetry()]);
        let mut m = metrics::compute(&trace, &[1.0; CHANNELS], &|_| [0.0; 3], &[]);
        m.tracking_cost = c;
        Some(m)
    };
    let results = vec![
        (
            "a".to_string(),
            vec![with_cost(1.0), with_cost(2.0), with_cost(3.0), None],
        ),
        (
            "b".to_string(),
            vec![with_cost(2.0), with_cost(2.0), None, with_cost(1.0)],
        ),
    ];
    let w = &wins(&results)[0];
    assert_eq!(w.metric, "tracking_cost");
    // a beats b in draw 0 (1 < 2) and draw 2 (b diverged); tie in draw 1.
    assert_eq!(w.counts, vec![vec![0, 2], vec![1, 0]]);
    assert!(wins_table(w).contains("| a | - | 2 |"));
}
