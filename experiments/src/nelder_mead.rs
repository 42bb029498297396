//! Nelder-Mead simplex minimisation (Nelder and Mead 1965, with the standard coefficients of
//! Lagarias et al. 1998: reflection 1, expansion 2, contraction 1/2, shrink 1/2).
//!
//! Derivative-free, so it can tune controller gains on whole simulated runs, whose cost is
//! neither smooth nor cheap. The budget counts cost evaluations (runs).
//!
//! This is not `argmin`'s `NelderMead`, because the gains `auvms tune` finds must stay what
//! they are, iterate for iterate, and argmin's differs wherever that is decided: it stops on
//! the sample standard deviation of the simplex's costs or on a count of iterations (each of
//! one to `n + 2` evaluations), not on a budget of evaluations and the spread between the best
//! and the worst vertex; its centroid multiplies by `1/n` and its expansion starts from the
//! reflected point (`c + 2 (x_r - c)`, not `c - 2 (x_w - c)`), which round differently; it
//! accepts an outside contraction that only ties the reflected point; and it orders a
//! non-finite cost as equal to any other, where a diverged run here counts as +infinity.

/// The best point found and how it was reached.
#[derive(Debug, Clone, PartialEq)]
pub struct Minimum {
    pub x: Vec<f64>,
    pub cost: f64,
    pub evaluations: usize,
}

const REFLECT: f64 = 1.0;
const EXPAND: f64 = 2.0;
const CONTRACT: f64 = 0.5;
const SHRINK: f64 = 0.5;

/// Minimises `cost` from `start`, with an initial simplex of `start` plus one vertex per
/// coordinate moved by `step[i]`; stops after `budget` evaluations or when the simplex's
/// costs agree within `tolerance`. A non-finite cost counts as +infinity (a run that diverged).
pub fn minimise(
    mut cost: impl FnMut(&[f64]) -> f64,
    start: &[f64],
    step: &[f64],
    budget: usize,
    tolerance: f64,
) -> Minimum {
    let n = start.len();
    let evaluations = std::cell::Cell::new(0usize);
    let mut eval = |x: &[f64]| {
        evaluations.set(evaluations.get() + 1);
        let c = cost(x);
        if c.is_finite() {
            c
        } else {
            f64::INFINITY
        }
    };
    let mut simplex: Vec<(Vec<f64>, f64)> = Vec::with_capacity(n + 1);
    simplex.push((start.to_vec(), eval(start)));
    for i in 0..n {
        let mut x = start.to_vec();
        x[i] += step[i];
        let c = eval(&x);
        simplex.push((x, c));
    }
    let along = |from: &[f64], to: &[f64], t: f64| -> Vec<f64> {
        from.iter().zip(to).map(|(a, b)| a + t * (b - a)).collect()
    };
    while evaluations.get() < budget {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        let (best, worst) = (simplex[0].1, simplex[n].1);
        if (worst - best).abs() <= tolerance * (1.0 + best.abs()) {
            break;
        }
        let centroid: Vec<f64> = (0..n)
            .map(|j| simplex[..n].iter().map(|(x, _)| x[j]).sum::<f64>() / n as f64)
            .collect();
        let worst_x = simplex[n].0.clone();
        let reflected = along(&centroid, &worst_x, -REFLECT);
        let reflected_cost = eval(&reflected);
        if reflected_cost < best {
            let expanded = along(&centroid, &worst_x, -EXPAND);
            let expanded_cost = eval(&expanded);
            simplex[n] = if expanded_cost < reflected_cost {
                (expanded, expanded_cost)
            } else {
                (reflected, reflected_cost)
            };
            continue;
        }
        if reflected_cost < simplex[n - 1].1 {
            simplex[n] = (reflected, reflected_cost);
            continue;
        }
        // Contract towards the better of the worst and the reflected point.
        let (toward, toward_cost) = if reflected_cost < worst {
            (reflected, reflected_cost)
        } else {
            (worst_x, worst)
        };
        let contracted = along(&centroid, &toward, CONTRACT);
        let contracted_cost = eval(&contracted);
        if contracted_cost < toward_cost {
            simplex[n] = (contracted, contracted_cost);
            continue;
        }
        let best_x = simplex[0].0.clone();
        for vertex in simplex.iter_mut().skip(1) {
            let x = along(&best_x, &vertex.0, SHRINK);
            let c = eval(&x);
            *vertex = (x, c);
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    let (x, cost) = simplex.swap_remove(0);
    Minimum {
        x,
        cost,
        evaluations: evaluations.get(),
    }
}
