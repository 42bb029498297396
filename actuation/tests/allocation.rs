//! The allocator: the KKT conditions on random demands, the pseudo-inverse wherever it is
//! within limits, an independent solver's optimum, the presets' attainable wrenches, failed
//! thrusters, direction keeping, the warm start.
//!
//! The independent solver enumerates every active set (each thruster free, at its lower or at
//! its upper bound: 3^8 sets), solves each face's equality-constrained problem with nalgebra's
//! dynamic LU, and keeps the feasible face minimiser of least cost. A strictly convex QP's
//! optimum is the minimiser of the face whose relative interior holds it, so that is the
//! optimum, found without the active-set method's steps, multipliers or warm start.

use auvms_actuation::{Actuation, Allocator, Wrench, MAX_THRUSTERS};
use nalgebra::{DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// The scenarios' actuator limits on the vehicle's six channels.
const LIMITS: Wrench = [1000.0, 1000.0, 1000.0, 300.0, 300.0, 300.0];

fn paper() -> Actuation {
    Actuation::load("paper_8_vectored").unwrap()
}

fn random_demand(rng: &mut Xoshiro256PlusPlus, reach: f64) -> Wrench {
    std::array::from_fn(|i| rng.random_range(-reach..reach) * LIMITS[i])
}

fn cost(h: &DMatrix<f64>, g: &DVector<f64>, u: &DVector<f64>) -> f64 {
    0.5 * u.dot(&(h * u)) - g.dot(u)
}

/// The optimum by enumerating the active sets of the first `n` thrusters.
fn enumerated(allocator: &Allocator, n: usize, demand: &Wrench) -> Vec<f64> {
    let (h8, g8) = allocator.quadratic_program(demand);
    let h = DMatrix::from_fn(n, n, |i, j| h8[(i, j)]);
    let g = DVector::from_fn(n, |i, _| g8[i]);
    let bounds: Vec<[f64; 2]> = (0..n).map(|i| allocator.bounds(i)).collect();
    let mut best: Option<(f64, DVector<f64>)> = None;
    for code in 0..3usize.pow(n as u32) {
        let mut fixed = vec![None; n];
        let mut c = code;
        for slot in fixed.iter_mut().enumerate() {
            let (i, f) = slot;
            *f = match c % 3 {
                0 => None,
                1 => Some(bounds[i][0]),
                _ => Some(bounds[i][1]),
            };
            c /= 3;
        }
        let free: Vec<usize> = (0..n).filter(|i| fixed[*i].is_none()).collect();
        let mut u = DVector::from_fn(n, |i, _| fixed[i].unwrap_or(0.0));
        if !free.is_empty() {
            let hf = DMatrix::from_fn(free.len(), free.len(), |a, b| h[(free[a], free[b])]);
            let rhs = DVector::from_fn(free.len(), |a, _| g[free[a]] - (h.row(free[a]) * &u)[0]);
            let Some(x) = hf.lu().solve(&rhs) else {
                continue;
            };
            for (a, i) in free.iter().enumerate() {
                u[*i] = x[a];
            }
        }
        let feasible = (0..n).all(|i| u[i] >= bounds[i][0] - 1e-9 && u[i] <= bounds[i][1] + 1e-9);
        if feasible {
            let value = cost(&h, &g, &u);
            if best.as_ref().is_none_or(|(b, _)| value < *b) {
                best = Some((value, u));
            }
        }
    }
    best.expect("the box holds a feasible point")
        .1
        .iter()
        .copied()
        .collect()
}

/// The KKT conditions of the box QP at `u`: within bounds; the gradient zero at a free
/// thruster, >= 0 at its lower bound, <= 0 at its upper.
fn assert_kkt(allocator: &Allocator, demand: &Wrench, u: &[f64; MAX_THRUSTERS]) {
    let gradient = allocator.gradient(u, demand);
    let (h, g) = allocator.quadratic_program(demand);
    let scale = 1.0 + g.amax() + (h * nalgebra::SVector::<f64, 8>::from(*u)).amax();
    let tolerance = 1e-9 * scale;
    for i in 0..allocator.count() {
        let [low, high] = allocator.bounds(i);
        assert!(
            u[i] >= low && u[i] <= high,
            "thruster {i}: {} outside [{low}, {high}]",
            u[i]
        );
        let at_low = u[i] == low;
        let at_high = u[i] == high;
        let ok = match (at_low, at_high) {
            (true, true) => true,
            (true, false) => gradient[i] >= -tolerance,
            (false, true) => gradient[i] <= tolerance,
            (false, false) => gradient[i].abs() <= tolerance,
        };
        assert!(
            ok,
            "{demand:?}: thruster {i} at {} in [{low}, {high}], gradient {}",
            u[i], gradient[i]
        );
    }
}

fn relative(a: &[f64], b: &[f64]) -> f64 {
    let diff = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt();
    let size = b.iter().map(|y| y * y).sum::<f64>().sqrt();
    diff / size.max(1e-9)
}

#[test]
fn the_kkt_conditions_hold_on_10000_random_demands_attainable_and_not() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0xA11_0CA7E);
    for vehicle in ["paper_8_vectored", "bluerov2_heavy_t200"] {
        let vehicle = Actuation::load(vehicle).unwrap();
        let mut allocator = vehicle.allocator();
        let (mut saturated, mut attained) = (0, 0);
        for k in 0..10_000 {
            if k == 5_000 {
                allocator.set_efficiency(2, 0.0);
                allocator.set_efficiency(5, 0.4);
            }
            // The BlueROV2's thrusters give a tenth of the paper vehicle's: up to 3 times
            // what the thrusters can, and well within it.
            let reach = if vehicle.file.name.starts_with("blue") {
                0.3
            } else {
                3.0
            };
            let size = rng.random_range(0.0..reach);
            let demand = random_demand(&mut rng, size);
            let allocation = allocator.solve(&demand);
            assert!(allocation.converged, "{demand:?}");
            assert_kkt(&allocator, &demand, &allocation.thrusts_n);
            assert_eq!(allocation.attained, allocator.wrench(&allocation.thrusts_n));
            if allocation.saturated {
                saturated += 1;
            } else {
                attained += 1;
            }
        }
        assert!(
            saturated > 1000 && attained > 1000,
            "{saturated} saturated, {attained} not"
        );
    }
}

#[test]
fn it_equals_the_pseudo_inverse_wherever_that_is_within_the_limits() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0x9_5EED);
    let mut allocator = paper().allocator();
    let mut compared = 0;
    for _ in 0..5_000 {
        let demand = random_demand(&mut rng, 1.0);
        let pseudo = allocator.pseudo_inverse(&demand);
        let within = (0..8).all(|i| {
            let [low, high] = allocator.bounds(i);
            pseudo[i] >= low && pseudo[i] <= high
        });
        let allocation = allocator.solve(&demand);
        if within {
            compared += 1;
            assert!(!allocation.saturated, "{demand:?}");
            assert!(
                relative(&allocation.thrusts_n, &pseudo) < 1e-6,
                "{demand:?}"
            );
        }
    }
    assert!(compared > 1000, "{compared}");
}

#[test]
fn it_agrees_with_an_independent_solver_to_1e_minus_6() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0x1_DEA);
    for name in ["paper_8_vectored", "bluerov2_heavy_t200"] {
        let vehicle = Actuation::load(name).unwrap();
        let mut allocator = vehicle.allocator();
        allocator.set_efficiency(1, 0.5);
        for _ in 0..120 {
            let reach = if name.starts_with("blue") { 0.2 } else { 2.0 };
            let size = rng.random_range(0.0..reach);
            let demand = random_demand(&mut rng, size);
            let allocation = allocator.solve(&demand);
            let reference = enumerated(&allocator, 8, &demand);
            let error = relative(&allocation.thrusts_n, &reference);
            assert!(error < 1e-6, "{name} {demand:?}: {error}");
        }
    }
}

#[test]
fn the_paper_vehicle_attains_every_corner_of_the_scenarios_limits() {
    let mut allocator = paper().allocator();
    for corner in 0..64 {
        let demand: Wrench = std::array::from_fn(|i| {
            if corner >> i & 1 == 1 {
                LIMITS[i]
            } else {
                -LIMITS[i]
            }
        });
        let allocation = allocator.solve(&demand);
        assert!(
            relative(&allocation.attained, &demand) < 1e-6,
            "{demand:?}: {:?}",
            allocation.attained
        );
    }
}

#[test]
fn a_failed_thruster_is_allocated_around() {
    let mut allocator = paper().allocator();
    let demand = [300.0, -150.0, 200.0, 40.0, -60.0, 80.0];
    let before = allocator.solve(&demand);
    assert!(!before.saturated);
    assert!(before.thrusts_n[0].abs() > 1.0);
    allocator.set_efficiency(0, 0.0);
    let after = allocator.solve(&demand);
    assert_eq!(after.thrusts_n[0], 0.0);
    assert!(!after.saturated, "a failed thruster is not a saturation");
    assert!(
        relative(&after.attained, &demand) < 1e-6,
        "{:?}",
        after.attained
    );
}

#[test]
fn direction_keeping_scales_an_unattainable_demand_into_the_attainable_set() {
    let vehicle = paper();
    let demand = [2500.0, 1800.0, -400.0, 100.0, 0.0, 250.0];
    let mut plain = vehicle.allocator();
    let least_squares = plain.solve(&demand);
    assert!(least_squares.saturated);
    let mut keeping = vehicle.file.clone();
    keeping.allocation.direction_keeping = true;
    let text = toml::to_string(&keeping).unwrap();
    let vehicle = Actuation::from_toml_str(&text, std::path::Path::new("keeping.toml")).unwrap();
    let mut allocator = vehicle.allocator();
    let allocation = allocator.solve(&demand);
    assert!(allocation.saturated && allocation.scale > 0.2 && allocation.scale < 1.0);
    let scaled: Vec<f64> = demand.iter().map(|d| d * allocation.scale).collect();
    assert!(
        relative(&allocation.attained, &scaled) < 1e-5,
        "{:?}",
        allocation.attained
    );
    // The largest such scale: a little more is out of reach.
    let beyond = demand.map(|d| d * allocation.scale * 1.001);
    let reach = plain.solve(&beyond);
    assert!(relative(&reach.attained, &beyond) > 1e-5);
    // Least squares leaves the direction; direction keeping does not.
    let cosine = |w: &Wrench| {
        let dot: f64 = w.iter().zip(&demand).map(|(a, b)| a * b).sum();
        dot / (w.iter().map(|a| a * a).sum::<f64>().sqrt()
            * demand.iter().map(|a| a * a).sum::<f64>().sqrt())
    };
    assert!(cosine(&allocation.attained) > 1.0 - 1e-9);
    assert!(cosine(&least_squares.attained) < 1.0 - 1e-6);
}

#[test]
fn a_repeated_demand_takes_one_iteration_from_the_warm_start() {
    let mut allocator = paper().allocator();
    let demand = [2500.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let first = allocator.solve(&demand);
    assert!(first.saturated && first.iterations > 1);
    let again = allocator.solve(&demand);
    assert_eq!(again.iterations, 1);
    assert_eq!(again.thrusts_n, first.thrusts_n);
}

#[test]
fn a_non_finite_demand_counts_as_zero_there() {
    let mut allocator = paper().allocator();
    let allocation = allocator.solve(&[f64::NAN, 100.0, f64::INFINITY, 0.0, 0.0, 0.0]);
    let clean = allocator.solve(&[0.0, 100.0, 0.0, 0.0, 0.0, 0.0]);
    assert!(allocation.thrusts_n.iter().all(|u| u.is_finite()));
    assert!(relative(&allocation.thrusts_n, &clean.thrusts_n) < 1e-12);
}

#[test]
fn b_maps_thrusts_to_the_body_wrench_of_each_thruster() {
    let vehicle = paper();
    let allocator = vehicle.allocator();
    let b = allocator.configuration();
    // Front starboard horizontal, at (0.35, 0.30, 0) pushing aft and to starboard.
    let s = 0.5f64.sqrt();
    let expected = [-s, s, 0.0, 0.0, 0.0, 0.35 * s + 0.30 * s];
    for (i, e) in expected.iter().enumerate() {
        assert!((b[(i, 0)] - e).abs() < 1e-12, "row {i}: {}", b[(i, 0)]);
    }
    let mut thrusts = [0.0; MAX_THRUSTERS];
    thrusts[4] = 10.0; // front starboard vertical, pushing down at (0.25, 0.35, 0)
    let wrench = allocator.wrench(&thrusts);
    let expected = [0.0, 0.0, 10.0, 3.5, -2.5, 0.0];
    assert!(relative(&wrench, &expected) < 1e-12, "{wrench:?}");
}
