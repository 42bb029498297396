//! Mamdani inference over triangular partitions, shared by the fuzzy tuner and the CFLC.
//!
//! Set shapes follow MATLAB's and scikit-fuzzy's convention: `n` triangles with their peaks
//! evenly spread over a range, each with a half-width of one spacing, so any input in the range
//! belongs to at most two neighbouring sets with memberships summing to one. Inputs outside the
//! range are clamped onto it. AND is `min`, implication `min` (clipping), aggregation `max`, and
//! the crisp output is the centroid of the aggregate over the output range only.
//!
//! Two evaluations are kept:
//! * [`partition_centroid`]: exact. On each interval between neighbouring output peaks only
//!   two clipped triangles are non-zero, so the aggregate there is the maximum of a falling and
//!   a rising clipped ramp; its area and first moment have a closed form. No allocation, no
//!   loops over sample points.
//! * [`sampled_centroid`]: the plain definition (every rule, every set, the centroid summed on
//!   evenly spaced sample points, as MATLAB's `evalfis` does with its own point count), kept as
//!   the reference the exact one is tested against.

/// A triangular membership function `trimf(x; left, peak, right)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Triangle {
    pub left: f64,
    pub peak: f64,
    pub right: f64,
}

impl Triangle {
    /// Membership in [0, 1]; a side of zero width is a vertical edge.
    pub fn membership(&self, x: f64) -> f64 {
        if x < self.left || x > self.right {
            0.0
        } else if x <= self.peak {
            if self.peak > self.left {
                (x - self.left) / (self.peak - self.left)
            } else {
                1.0
            }
        } else if self.right > self.peak {
            (self.right - x) / (self.right - self.peak)
        } else {
            1.0
        }
    }
}

/// `N` evenly spaced triangles over `[lo, hi]` (`lo < hi`, `N >= 2`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Partition<const N: usize> {
    pub lo: f64,
    pub hi: f64,
    /// `(N - 1) / (hi - lo)`: peaks per unit of input, kept so fuzzifying needs no division.
    per_unit: f64,
}

/// The two sets an input belongs to: `index` with membership `1 - upper`, and `index + 1` with
/// membership `upper`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fuzzified {
    pub index: usize,
    pub upper: f64,
}

impl Fuzzified {
    /// `(set, membership)` for both neighbours.
    pub fn pairs(&self) -> [(usize, f64); 2] {
        [(self.index, 1.0 - self.upper), (self.index + 1, self.upper)]
    }
}

impl<const N: usize> Partition<N> {
    pub const fn new(lo: f64, hi: f64) -> Self {
        Self {
            lo,
            hi,
            per_unit: (N - 1) as f64 / (hi - lo),
        }
    }

    /// Spacing between peaks, which is also each triangle's half-width.
    pub fn spacing(&self) -> f64 {
        (self.hi - self.lo) / (N - 1) as f64
    }

    /// Peak of set `i`.
    pub fn centre(&self, i: usize) -> f64 {
        self.lo + i as f64 * self.spacing()
    }

    /// Set `i` as a triangle (the outer two extend half a triangle beyond the range).
    pub fn triangle(&self, i: usize) -> Triangle {
        let c = self.centre(i);
        let d = self.spacing();
        Triangle {
            left: c - d,
            peak: c,
            right: c + d,
        }
    }

    /// Clamps `x` onto the range and finds its two sets. A NaN input lands on the lowest set
    /// (`f64::max` drops a NaN).
    pub fn fuzzify(&self, x: f64) -> Fuzzified {
        let position = ((x - self.lo) * self.per_unit).max(0.0).min((N - 1) as f64);
        // Interval index in 0..N-1; the top end belongs to the last interval.
        let index = (position as usize).min(N - 2);
        Fuzzified {
            index,
            upper: position - index as f64,
        }
    }

    /// Maps a position `t` in [0, 1] of the range back to a value.
    pub fn at(&self, t: f64) -> f64 {
        self.lo + t * (self.hi - self.lo)
    }
}

/// Centroid, as a fraction `t` in [0, 1] of the output range, of the union of `N` evenly spaced
/// output triangles each clipped at `alpha[i]` in [0, 1]. Exact for this piecewise-linear
/// aggregate. Returns the middle (0.5) when nothing fires.
pub fn partition_centroid<const N: usize>(alpha: &[f64; N]) -> f64 {
    let mut area = 0.0;
    let mut moment = 0.0;
    for j in 0..N - 1 {
        let (segment_area, segment_moment) = clipped_pair_integrals(alpha[j], alpha[j + 1]);
        area += segment_area;
        moment += j as f64 * segment_area + segment_moment;
    }
    // x = (j + u) w on segment j with width w = 1 / (N - 1).
    if area > 0.0 {
        moment / (area * (N - 1) as f64)
    } else {
        0.5
    }
}

/// [`partition_centroid`] of two three-set outputs at once, `[t(alpha), t(beta)]`, with the
/// same operations in the same order (so the same bits): the four neighbouring pairs
/// `(alpha_0, alpha_1)`, `(alpha_1, alpha_2)`, `(beta_0, beta_1)`, `(beta_1, beta_2)` go
/// through `clipped_pair_integrals` as four lanes of straight-line code, which the compiler
/// turns into vector instructions, instead of four scalar calls with a branch each.
#[inline(always)]
pub fn three_set_centroids(alpha: &[f64; 3], beta: &[f64; 3]) -> [f64; 2] {
    let a = [alpha[0], alpha[1], beta[0], beta[1]];
    let b = [alpha[1], alpha[2], beta[1], beta[2]];
    let mut area = [0.0; 4];
    let mut moment = [0.0; 4];
    for l in 0..4 {
        (area[l], moment[l]) = clipped_pair_integrals(a[l], b[l]);
    }
    // As partition_centroid::<3>: segment 0 adds (area0, moment0), segment 1 adds
    // (area1, 1 * area1 + moment1); x = (j + u) / 2. Both quotients are formed before the
    // nothing-fired test (0 / 0 is then discarded), so the two divisions run as one.
    let mut t = [0.0; 2];
    for (o, t) in t.iter_mut().enumerate() {
        let first = 2 * o;
        let total_area = 0.0 + area[first] + area[first + 1];
        let total_moment =
            0.0 + (0.0 * area[first] + moment[first]) + (area[first + 1] + moment[first + 1]);
        let quotient = total_moment / (total_area * 2.0);
        *t = if total_area > 0.0 { quotient } else { 0.5 };
    }
    t
}

/// Area and first moment over `u` in [0, 1] of `g(u) = max(min(a, 1 - u), min(b, u))`: the
/// aggregate between two neighbouring peaks, the left set falling and clipped at `a`, the right
/// set rising and clipped at `b`.
///
/// Mirroring `u -> 1 - u` swaps `a` and `b`, keeps the area and turns the moment `M` into
/// `area - M`, so only `a <= b` is worked out. Then `min(a, 1 - u) - min(b, u)` never
/// increases and the two sides cross once, at height and abscissa `v = min(a, 1/2)`: `g` is
/// the plateau `a` on `[0, p]` with `p = min(v, 1 - a)`, the ramp `1 - u` on `[p, v]`, the
/// ramp `u` on `[v, b]` and the plateau `b` on `[b, 1]`. Branch-free apart from the mirror.
#[inline(always)]
fn clipped_pair_integrals(a: f64, b: f64) -> (f64, f64) {
    const THIRD: f64 = 1.0 / 3.0;
    let mirrored = a > b;
    let (low, high) = if mirrored { (b, a) } else { (a, b) };
    let v = min_of(low, 0.5);
    let p = min_of(v, 1.0 - low);
    let (p2, v2, h2) = (p * p, v * v, high * high);
    let (p3, v3, h3) = (p2 * p, v2 * v, h2 * high);
    // Plateau `low` on [0, p].
    let mut area = low * p;
    let mut moment = 0.5 * low * p2;
    // Ramp 1 - u on [p, v].
    area += (v - p) - 0.5 * (v2 - p2);
    moment += 0.5 * (v2 - p2) - THIRD * (v3 - p3);
    // Ramp u on [v, high].
    area += 0.5 * (h2 - v2);
    moment += THIRD * (h3 - v3);
    // Plateau `high` on [high, 1].
    area += high * (1.0 - high);
    moment += 0.5 * high * (1.0 - h2);
    (area, if mirrored { area - moment } else { moment })
}

/// `min(a, b)` for operands that are never NaN (memberships and clipping levels): one
/// compare-and-select (`minsd`) instead of `f64::min`'s NaN handling, same result otherwise.
#[inline(always)]
pub fn min_of(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

/// `max(a, b)` for operands that are never NaN; see [`min_of`].
#[inline(always)]
pub fn max_of(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

/// A two-input Mamdani system described plainly, for the sampled reference evaluation.
#[derive(Debug, Clone, Copy)]
pub struct MamdaniSpec<'a, const NI: usize, const NO: usize> {
    /// Sets of the column input (the tables' `e`).
    pub column_input: Partition<NI>,
    /// Sets of the row input (the tables' `e_dot`).
    pub row_input: Partition<NI>,
    pub output: Partition<NO>,
    /// `rules[row][column]` = output set index.
    pub rules: &'a [[usize; NI]; NI],
}

/// The reference evaluation: fires every rule with `min` of the two memberships (each
/// computed from its triangle, inputs clamped), clips each rule's output triangle, takes the
/// `max` over rules at each of `points` evenly spaced output values (range ends included), and
/// returns the sampled centroid `sum(x mu) / sum(mu)`. Falls back to the middle when nothing
/// fires. Plain, slow and allocation-free.
pub fn sampled_centroid<const NI: usize, const NO: usize>(
    spec: &MamdaniSpec<'_, NI, NO>,
    column_value: f64,
    row_value: f64,
    points: usize,
) -> f64 {
    let column_value = column_value.clamp(spec.column_input.lo, spec.column_input.hi);
    let row_value = row_value.clamp(spec.row_input.lo, spec.row_input.hi);
    let mut strength = [[0.0; NI]; NI];
    for (r, row) in strength.iter_mut().enumerate() {
        for (c, cell) in row.iter_mut().enumerate() {
            *cell = spec
                .row_input
                .triangle(r)
                .membership(row_value)
                .min(spec.column_input.triangle(c).membership(column_value));
        }
    }
    let mut sum_mu = 0.0;
    let mut sum_x_mu = 0.0;
    for i in 0..points {
        let x = spec.output.at(i as f64 / (points - 1) as f64);
        let mut mu: f64 = 0.0;
        for (r, row) in strength.iter().enumerate() {
            // A rule that does not fire clips its set to zero and adds nothing to the max.
            for (c, &w) in row.iter().enumerate().filter(|(_, &w)| w > 0.0) {
                let set = spec.output.triangle(spec.rules[r][c]);
                mu = mu.max(w.min(set.membership(x)));
            }
        }
        sum_mu += mu;
        sum_x_mu += x * mu;
    }
    if sum_mu > 0.0 {
        sum_x_mu / sum_mu
    } else {
        spec.output.at(0.5)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const UNIT: Partition<3> = Partition::new(0.0, 1.0);

    #[test]
    fn single_full_set_centroids_are_the_triangle_centroids() {
        assert!((partition_centroid(&[1.0, 0.0, 0.0]) - 1.0 / 6.0).abs() < 1e-15);
        assert!((partition_centroid(&[0.0, 1.0, 0.0]) - 0.5).abs() < 1e-15);
        assert!((partition_centroid(&[0.0, 0.0, 1.0]) - 5.0 / 6.0).abs() < 1e-15);
    }

    #[test]
    fn clipped_pair_integrals_match_fine_trapezoid_sums() {
        const STEPS: usize = 200_000;
        for &(a, b) in &[
            (0.3_f64, 0.8_f64),
            (0.8, 0.3),
            (0.5, 0.5),
            (0.0, 0.7),
            (1.0, 0.2),
            (0.1, 0.1),
        ] {
            let g = |u: f64| a.min(1.0 - u).max(b.min(u));
            let (mut area, mut moment) = (0.0, 0.0);
            for i in 0..STEPS {
                let (u0, u1) = (i as f64 / STEPS as f64, (i + 1) as f64 / STEPS as f64);
                area += 0.5 * (g(u0) + g(u1)) * (u1 - u0);
                moment += 0.5 * (u0 * g(u0) + u1 * g(u1)) * (u1 - u0);
            }
            let (exact_area, exact_moment) = clipped_pair_integrals(a, b);
            assert!((area - exact_area).abs() < 1e-9, "area a={a} b={b}");
            assert!((moment - exact_moment).abs() < 1e-9, "moment a={a} b={b}");
        }
    }

    #[test]
    fn fuzzify_splits_membership_between_two_neighbours() {
        let f = UNIT.fuzzify(0.75);
        assert_eq!(f.index, 1);
        assert!((f.upper - 0.5).abs() < 1e-15);
        assert_eq!(
            UNIT.fuzzify(7.0),
            Fuzzified {
                index: 1,
                upper: 1.0
            }
        );
        assert_eq!(
            UNIT.fuzzify(-7.0),
            Fuzzified {
                index: 0,
                upper: 0.0
            }
        );
    }
}
