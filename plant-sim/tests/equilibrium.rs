//! The neutrally buoyant system at rest stays at rest; a roll offset is restored.
// Channels are indexed in parallel arrays (q, qd, b0, limits): index loops read best.
#![allow(clippy::needless_range_loop)]

use crate::common;
use crate::common::{run_for, still_scenario, ZERO};
use plant_sim::Simulator;
use std::f64::consts::{FRAC_PI_3, FRAC_PI_6};

const HOLD_SECONDS: f64 = 10.0;
const MAX_DRIFT_M: f64 = 1e-6;

#[test]
fn the_system_at_rest_in_still_water_stays_put_in_any_arm_configuration() {
    for arm in [
        [0.0, 0.0, 0.0],
        [FRAC_PI_3, FRAC_PI_6, 0.3491],
        [-2.0, 1.2, -0.7],
    ] {
        let mut q = ZERO;
        q[..3].copy_from_slice(&[1.0, -2.0, 3.0]);
        q[6..].copy_from_slice(&arm);
        let mut sim =
            Simulator::new(&plant_sim::default_model(), &still_scenario(q, ZERO)).unwrap();
        let mut worst: f64 = 0.0;
        run_for(&mut sim, HOLD_SECONDS, &ZERO, |s| {
            let now = s.snapshot().q;
            for i in 0..9 {
                worst = worst.max((now[i] - q[i]).abs());
            }
        });
        assert!(worst < MAX_DRIFT_M, "arm {arm:?}: drift {worst:e}");
    }
}

#[test]
fn a_ten_degree_roll_offset_decays_back_towards_zero() {
    let roll0 = 10f64.to_radians();
    let mut q = ZERO;
    q[3] = roll0;
    let mut sim = Simulator::new(&plant_sim::default_model(), &still_scenario(q, ZERO)).unwrap();
    // Peak |roll| in consecutive 5 s windows must shrink.
    let mut peaks = vec![0.0f64; 6];
    let mut k = 0usize;
    run_for(&mut sim, 30.0, &ZERO, |s| {
        let w = ((k as f64) * 1e-3 / 5.0) as usize;
        if w < peaks.len() {
            peaks[w] = peaks[w].max(s.snapshot().q[3].abs());
        }
        k += 1;
    });
    for w in 1..peaks.len() {
        assert!(peaks[w] < peaks[w - 1], "peaks {peaks:?}");
    }
    let last = sim.snapshot().q[3];
    assert!(last.abs() < 0.05 * roll0, "roll after 30 s: {last}");
}

/// Saltier water lifts the neutrally buoyant vehicle: after a density step from 1025 to
/// 1030 kg/m^3 its buoyancy exceeds its weight by `5 g V`, so it rises (z falls, NED), and it
/// stays put without the change.
#[test]
fn a_density_increase_makes_the_vehicle_rise() {
    let still = plant_sim::simulate::OpenLoopRun::default().scenario();
    let mut salty = still.clone();
    salty.density_changes = vec![auvms_scenario::DensityChange {
        start_s: 0.5,
        duration_s: 0.0,
        density_kg_m3: 1030.0,
    }];
    let depth_after = |scenario: &auvms_scenario::Scenario| {
        let mut sim = plant_sim::Simulator::new(&plant_sim::default_model(), scenario).unwrap();
        common::run_for(&mut sim, 3.0, &common::ZERO, |_| {});
        assert_eq!(
            sim.water_density_kg_m3(),
            scenario
                .density_changes
                .last()
                .map_or(1025.0, |c| c.density_kg_m3)
        );
        sim.snapshot().q[2] - scenario.initial.q[2]
    };
    let (still_dz, salty_dz) = (depth_after(&still), depth_after(&salty));
    assert!(
        still_dz.abs() < 1e-4,
        "still water moved the vehicle {still_dz} m"
    );
    assert!(salty_dz < -0.01, "saltier water moved it {salty_dz} m");
}
