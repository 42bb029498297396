//! Thrust allocation: from a body wrench demand to thruster thrusts within their limits.
//!
//! The problem (Härkegård's weighted least-squares control allocation):
//! `min |W (B u - tau)|^2 + eps u' W_u u` subject to `lower <= u <= upper`, with `B` the
//! thrust-configuration matrix (6 x N), `W` the wrench weights, `W_u` the thruster weights and
//! the bounds each thruster's reverse and forward limits times its efficiency. With `H = B' W^2
//! B + eps W_u` (positive definite) and `g = B' W^2 tau` it is the box-constrained QP
//! `min 1/2 u' H u - g' u`, solved by a primal active-set method: each iteration solves the
//! equality-constrained problem with the active thrusters held at their bounds (one 8 x 8
//! Cholesky factorisation on the stack), steps towards it until a free thruster meets a bound
//! (which joins the active set), or, at the subproblem's minimum, frees the active thruster
//! whose multiplier has the wrong sign; none left means the KKT conditions hold. The active set
//! and the thrusts of the previous solve start the next (one or two iterations a tick in
//! steady operation), and a cap on the iterations bounds the time of any solve (the result is
//! then feasible, not optimal).
//!
//! Thrusters beyond the vehicle's count are padded as thrusters fixed at zero, so every solve
//! works on the same fixed-size types and nothing allocates.

use nalgebra::{SMatrix, SVector};

use crate::MAX_THRUSTERS;

/// A body wrench `[X, Y, Z, K, M, N]`: forces (N) along and moments (N m) about the hull axes
/// (x forward, y starboard, z down).
pub type Wrench = [f64; 6];
/// The thrust-configuration matrix, one column per thruster (zero columns past the count).
pub type ConfigurationMatrix = SMatrix<f64, 6, MAX_THRUSTERS>;

type Mat = SMatrix<f64, MAX_THRUSTERS, MAX_THRUSTERS>;
type Vector = SVector<f64, MAX_THRUSTERS>;
type Vector6 = SVector<f64, 6>;

/// Halvings of the scale a direction-keeping solve searches: the scale to 1e-9.
const DIRECTION_BISECTIONS: u32 = 30;
/// A demand counts as attained when its weighted residual is at most this fraction of it.
const ATTAINED_RELATIVE: f64 = 1e-6;

/// One solve's answer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Allocation {
    /// Thrust per thruster, N (zero past the vehicle's count).
    pub thrusts_n: [f64; MAX_THRUSTERS],
    /// `B u`: the wrench those thrusts exert.
    pub attained: Wrench,
    /// Some thruster that could move was held at a limit: the demand needed more than the
    /// thrusters give (or was scaled down, with direction keeping).
    pub saturated: bool,
    /// The factor the demand was scaled by (1 unless direction keeping scaled it).
    pub scale: f64,
    /// Active-set iterations this solve took (all of them, with direction keeping).
    pub iterations: u32,
    /// The KKT conditions held within the iteration cap.
    pub converged: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Bound {
    Free,
    Lower,
    Upper,
    /// Lower equals upper: a failed or padded thruster, not a saturation.
    Fixed,
}

/// The allocator's settings, from the file's `[allocation]` and thruster weights.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AllocatorSettings {
    pub wrench_weights: Wrench,
    pub regularisation: f64,
    pub max_iterations: u32,
    pub direction_keeping: bool,
}

/// The allocator: geometry, weights and limits fixed at construction, the warm start and the
/// thrusters' run-time efficiencies carried from solve to solve.
#[derive(Debug, Clone)]
pub struct Allocator {
    count: usize,
    b: ConfigurationMatrix,
    /// `W^2` per wrench axis.
    w2: Vector6,
    /// `B' W^2`.
    bt_w2: SMatrix<f64, MAX_THRUSTERS, 6>,
    h: Mat,
    /// Fossen's weighted pseudo-inverse `W_u^-1 B' (B W_u^-1 B')^-1` (6 x N through SVD, so a
    /// rank-deficient layout gets the least-squares one).
    pseudo_inverse: SMatrix<f64, MAX_THRUSTERS, 6>,
    forward_n: [f64; MAX_THRUSTERS],
    reverse_n: [f64; MAX_THRUSTERS],
    efficiency: [f64; MAX_THRUSTERS],
    lower: Vector,
    upper: Vector,
    bounds: [Bound; MAX_THRUSTERS],
    u: Vector,
    max_iterations: u32,
    direction_keeping: bool,
}

/// One thruster as the allocator sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AllocatedThruster {
    /// The wrench of one newton of thrust (a column of `B`).
    pub column: Wrench,
    pub forward_limit_n: f64,
    pub reverse_limit_n: f64,
    pub efficiency: f64,
    pub weight: f64,
}

impl Allocator {
    /// An allocator for `thrusters` (at most [`MAX_THRUSTERS`]; extra ones are ignored).
    pub fn new(thrusters: &[AllocatedThruster], settings: &AllocatorSettings) -> Self {
        let count = thrusters.len().min(MAX_THRUSTERS);
        let mut b = ConfigurationMatrix::zeros();
        let mut inverse_weights = Vector::zeros();
        let mut regularisation = Vector::from_element(settings.regularisation);
        for (i, t) in thrusters.iter().take(count).enumerate() {
            b.set_column(i, &Vector6::from(t.column));
            inverse_weights[i] = 1.0 / t.weight;
            regularisation[i] = settings.regularisation * t.weight;
        }
        let w2 = Vector6::from(settings.wrench_weights.map(|w| w * w));
        let bt_w2 = b.transpose() * Mat6::from_diagonal(&w2);
        let h = bt_w2 * b + Mat::from_diagonal(&regularisation);
        // W_u^-1/2 (B W_u^-1/2)^+ is W_u^-1 B' (B W_u^-1 B')^-1 at full rank.
        let root = Mat::from_diagonal(&inverse_weights.map(f64::sqrt));
        let scaled = b * root;
        let pseudo_inverse = root
            * scaled
                .pseudo_inverse(1e-12)
                .unwrap_or_else(|_| SMatrix::zeros());
        let mut allocator = Self {
            count,
            b,
            w2,
            bt_w2,
            h,
            pseudo_inverse,
            forward_n: [0.0; MAX_THRUSTERS],
            reverse_n: [0.0; MAX_THRUSTERS],
            efficiency: [0.0; MAX_THRUSTERS],
            lower: Vector::zeros(),
            upper: Vector::zeros(),
            bounds: [Bound::Free; MAX_THRUSTERS],
            u: Vector::zeros(),
            max_iterations: settings.max_iterations.max(1),
            direction_keeping: settings.direction_keeping,
        };
        for (i, t) in thrusters.iter().take(count).enumerate() {
            allocator.forward_n[i] = t.forward_limit_n;
            allocator.reverse_n[i] = t.reverse_limit_n;
            allocator.set_efficiency(i, t.efficiency);
        }
        allocator
    }

    /// The thrusters the allocator distributes over.
    pub fn count(&self) -> usize {
        self.count
    }

    /// `B`: column `i` is the body wrench of one newton of thruster `i`.
    pub fn configuration(&self) -> &ConfigurationMatrix {
        &self.b
    }

    /// `B u` for thrusts `u` (N), the body wrench they exert.
    pub fn wrench(&self, thrusts_n: &[f64; MAX_THRUSTERS]) -> Wrench {
        (self.b * Vector::from(*thrusts_n)).into()
    }

    /// Tells the allocator thruster `i` delivers `efficiency` of its thrust from now on (0: it
    /// has failed; the others take its share). Its limits scale with it.
    pub fn set_efficiency(&mut self, i: usize, efficiency: f64) {
        if i >= self.count {
            return;
        }
        let e = if efficiency.is_finite() {
            efficiency.clamp(0.0, 1.0)
        } else {
            0.0
        };
        self.efficiency[i] = e;
        self.lower[i] = -e * self.reverse_n[i];
        self.upper[i] = e * self.forward_n[i];
    }

    /// The efficiency the allocator assumes for thruster `i`.
    pub fn efficiency(&self, i: usize) -> f64 {
        self.efficiency.get(i).copied().unwrap_or(0.0)
    }

    /// Thruster `i`'s bounds `[lower, upper]`, N (zero past the count).
    pub fn bounds(&self, i: usize) -> [f64; 2] {
        if i < MAX_THRUSTERS {
            [self.lower[i], self.upper[i]]
        } else {
            [0.0; 2]
        }
    }

    /// Fossen's weighted pseudo-inverse of the demand, limits ignored (zero past the count).
    pub fn pseudo_inverse(&self, demand: &Wrench) -> [f64; MAX_THRUSTERS] {
        (self.pseudo_inverse * Vector6::from(finite_or_zero(demand))).into()
    }

    /// The box-constrained least-squares allocation of `demand` (a non-finite entry counts as
    /// zero), warm-started from the previous solve.
    pub fn solve(&mut self, demand: &Wrench) -> Allocation {
        let demand = Vector6::from(finite_or_zero(demand));
        let (mut iterations, mut converged) = self.active_set(&demand);
        let mut scale = 1.0;
        if self.direction_keeping && !self.attains(&demand) {
            // The attainable set is convex and holds 0: bisect the largest scale it holds.
            let (mut low, mut high) = (0.0, 1.0);
            let mut best = (Vector::zeros(), [Bound::Free; MAX_THRUSTERS]);
            for _ in 0..DIRECTION_BISECTIONS {
                let mid = 0.5 * (low + high);
                let (n, ok) = self.active_set(&(demand * mid));
                iterations += n;
                converged &= ok;
                if self.attains(&(demand * mid)) {
                    low = mid;
                    best = (self.u, self.bounds);
                } else {
                    high = mid;
                }
            }
            (self.u, self.bounds) = best;
            scale = low;
        }
        let saturated = scale < 1.0
            || self.bounds[..self.count]
                .iter()
                .any(|b| matches!(b, Bound::Lower | Bound::Upper));
        Allocation {
            thrusts_n: self.u.into(),
            attained: (self.b * self.u).into(),
            saturated,
            scale,
            iterations,
            converged,
        }
    }

    /// The current thrusts attain `demand` to [`ATTAINED_RELATIVE`] of it.
    fn attains(&self, demand: &Vector6) -> bool {
        let residual = (self.b * self.u - demand).component_mul(&self.w2.map(f64::sqrt));
        let size = demand.component_mul(&self.w2.map(f64::sqrt)).norm();
        residual.norm() <= ATTAINED_RELATIVE * size
    }

    /// The active-set iterations for one demand: (iterations, converged).
    fn active_set(&mut self, demand: &Vector6) -> (u32, bool) {
        let g = self.bt_w2 * demand;
        self.warm_start();
        for iteration in 1..=self.max_iterations {
            let Some(target) = self.subproblem(&g) else {
                return (iteration, false);
            };
            let step = target - self.u;
            // The largest fraction of the step that keeps every free thruster in bounds.
            let mut alpha = 1.0;
            let mut blocking = None;
            for i in 0..MAX_THRUSTERS {
                if self.bounds[i] != Bound::Free {
                    continue;
                }
                let (limit, side) = if target[i] > self.upper[i] {
                    (self.upper[i], Bound::Upper)
                } else if target[i] < self.lower[i] {
                    (self.lower[i], Bound::Lower)
                } else {
                    continue;
                };
                let fraction = ((limit - self.u[i]) / step[i]).clamp(0.0, 1.0);
                if fraction < alpha || blocking.is_none() {
                    alpha = fraction;
                    blocking = Some((i, side, limit));
                }
            }
            match blocking {
                Some((i, side, limit)) => {
                    self.u += step * alpha;
                    self.u[i] = limit;
                    self.bounds[i] = side;
                }
                None => {
                    self.u = target;
                    match self.most_negative_multiplier(&g) {
                        Some(i) => self.bounds[i] = Bound::Free,
                        None => return (iteration, true),
                    }
                }
            }
        }
        (self.max_iterations, false)
    }

    /// Keeps the previous active set where it still makes sense, and the thrusts within the
    /// (possibly changed) bounds.
    fn warm_start(&mut self) {
        for i in 0..MAX_THRUSTERS {
            if self.lower[i] >= self.upper[i] {
                self.bounds[i] = Bound::Fixed;
                self.u[i] = self.lower[i];
                continue;
            }
            match self.bounds[i] {
                Bound::Lower => self.u[i] = self.lower[i],
                Bound::Upper => self.u[i] = self.upper[i],
                Bound::Free | Bound::Fixed => {
                    self.bounds[i] = Bound::Free;
                    self.u[i] = self.u[i].clamp(self.lower[i], self.upper[i]);
                }
            }
        }
    }

    /// The minimiser of `1/2 u' H u - g' u` with every non-free thruster held where it is.
    fn subproblem(&self, g: &Vector) -> Option<Vector> {
        let mut m = self.h;
        let mut rhs = *g;
        for i in 0..MAX_THRUSTERS {
            if self.bounds[i] == Bound::Free {
                continue;
            }
            for j in 0..MAX_THRUSTERS {
                if self.bounds[j] == Bound::Free {
                    rhs[j] -= self.h[(j, i)] * self.u[i];
                }
                m[(i, j)] = 0.0;
                m[(j, i)] = 0.0;
            }
            m[(i, i)] = 1.0;
            rhs[i] = self.u[i];
        }
        m.cholesky().map(|c| c.solve(&rhs))
    }

    /// The thruster at a limit whose multiplier is most negative (releasing it lowers the
    /// cost), if any beyond the rounding tolerance.
    fn most_negative_multiplier(&self, g: &Vector) -> Option<usize> {
        let gradient = self.h * self.u - g;
        let tolerance = 1e-12 * (1.0 + g.amax() + (self.h * self.u).amax());
        let mut worst = None;
        let mut worst_value = -tolerance;
        for i in 0..MAX_THRUSTERS {
            let multiplier = match self.bounds[i] {
                Bound::Lower => gradient[i],
                Bound::Upper => -gradient[i],
                Bound::Free | Bound::Fixed => continue,
            };
            if multiplier < worst_value {
                worst_value = multiplier;
                worst = Some(i);
            }
        }
        worst
    }

    /// The objective's gradient `H u - g` at `thrusts_n` for `demand`: what the KKT
    /// conditions are checked against (zero for a free thruster, >= 0 at a lower bound, <= 0
    /// at an upper one).
    pub fn gradient(
        &self,
        thrusts_n: &[f64; MAX_THRUSTERS],
        demand: &Wrench,
    ) -> [f64; MAX_THRUSTERS] {
        let g = self.bt_w2 * Vector6::from(finite_or_zero(demand));
        (self.h * Vector::from(*thrusts_n) - g).into()
    }

    /// `H` and `g` of the QP for `demand`, for an independent solver to check against.
    pub fn quadratic_program(&self, demand: &Wrench) -> (Mat, Vector) {
        (self.h, self.bt_w2 * Vector6::from(finite_or_zero(demand)))
    }
}

type Mat6 = SMatrix<f64, 6, 6>;

fn finite_or_zero(w: &Wrench) -> Wrench {
    w.map(|v| if v.is_finite() { v } else { 0.0 })
}
