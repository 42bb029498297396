//! The fuzzy self-tuner of FSMADRC (paper section 3.2, Tables 2 and 3): chooses the sliding
//! gain `k` and the observer bandwidth `w_o` of one channel from the tracking error and its
//! derivative, on the principle "large errors, low gains; small errors, high gains".

use super::fuzzy::{partition_centroid, sampled_centroid, MamdaniSpec, Partition};

/// An output set of `k` or `w_o`: small, medium, big.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    S = 0,
    M = 1,
    B = 2,
}

/// The seven input sets, in index order: NB, NM, NS, Z, PS, PM, PB.
pub const INPUT_SETS: [&str; 7] = ["NB", "NM", "NS", "Z", "PS", "PM", "PB"];

use Level::{B, M, S};

/// Table 2, rules for `k`: `K_RULES[e_dot][e]`.
///
/// Convention: the paper's header reads "k1, e1_dot, e1"; we read **rows as `e_dot`** (NB at the
/// top to PB at the bottom) and **columns as `e`** (NB on the left to PB on the right), as
/// DESIGN.md section 5 fixes. Swapping the convention means transposing this one table (and
/// [`W_O_RULES`]); both tables happen to be symmetric under NB<->PB in each axis, but not under
/// transposition.
pub const K_RULES: [[Level; 7]; 7] = [
    [S, S, M, M, M, S, S],
    [S, S, M, B, M, S, S],
    [S, M, M, B, M, M, S],
    [S, M, B, B, B, M, S],
    [S, M, M, B, M, M, S],
    [S, S, M, B, M, S, S],
    [S, S, M, M, M, S, S],
];

/// Table 3, rules for `w_o`: `W_O_RULES[e_dot][e]`, the same convention as [`K_RULES`].
pub const W_O_RULES: [[Level; 7]; 7] = [
    [B, B, B, M, B, B, B],
    [B, B, M, M, M, B, B],
    [B, M, M, S, M, M, B],
    [M, M, S, S, S, M, M],
    [B, M, M, S, M, M, B],
    [B, B, M, M, M, B, B],
    [B, B, B, M, B, B, B],
];

/// The tuner's ranges. Inputs are clamped onto theirs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TunerRanges {
    /// `e = r - y` in `[-e_max, e_max]` (m or rad). Paper: 0.3.
    pub e_max: f64,
    /// `e_dot` in `[-e_dot_max, e_dot_max]` (m/s or rad/s). Paper: 3.
    pub e_dot_max: f64,
    /// `k` in `[k_min, k_max]` (1/s). Paper: [1, 15].
    pub k_min: f64,
    pub k_max: f64,
    /// `w_o` in `[w_o_min, w_o_max]` (rad/s). Paper: [400, 1200].
    pub w_o_min: f64,
    pub w_o_max: f64,
}

impl Default for TunerRanges {
    /// The paper's ranges (sections 3.2 and 5).
    fn default() -> Self {
        Self {
            e_max: 0.3,
            e_dot_max: 3.0,
            k_min: 1.0,
            k_max: 15.0,
            w_o_min: 400.0,
            w_o_max: 1200.0,
        }
    }
}

/// The gains chosen for one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TunedGains {
    /// Sliding gain `k`, 1/s.
    pub k: f64,
    /// Observer bandwidth `w_o`, rad/s.
    pub w_o: f64,
}

/// One channel's Mamdani tuner: seven triangles per input, three per output, min / min / max /
/// centroid.
///
/// With the centroid taken over the output range, the outputs never reach the range's ends: a
/// lone fully fired S set gives `lo + range/6` and B gives `hi - range/6`, so with the paper's
/// ranges `k` stays within [3.33, 12.67] and `w_o` within [533.3, 1066.7].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FuzzyTuner {
    e: Partition<7>,
    e_dot: Partition<7>,
    k: Partition<3>,
    w_o: Partition<3>,
}

impl Default for FuzzyTuner {
    fn default() -> Self {
        Self::new(&TunerRanges::default())
    }
}

impl FuzzyTuner {
    /// Ranges must be non-empty and finite (the controller config checks them).
    pub fn new(ranges: &TunerRanges) -> Self {
        Self {
            e: Partition::new(-ranges.e_max, ranges.e_max),
            e_dot: Partition::new(-ranges.e_dot_max, ranges.e_dot_max),
            k: Partition::new(ranges.k_min, ranges.k_max),
            w_o: Partition::new(ranges.w_o_min, ranges.w_o_max),
        }
    }

    /// `(k, w_o)` for `e = r - y` and its derivative, with the exact centroid. At most four
    /// rules fire (two sets per input); allocation-free.
    pub fn tune(&self, e: f64, e_dot: f64) -> TunedGains {
        let column = self.e.fuzzify(e);
        let row = self.e_dot.fuzzify(e_dot);
        let mut alpha_k = [0.0_f64; 3];
        let mut alpha_w = [0.0_f64; 3];
        for (r, mu_row) in row.pairs() {
            for (c, mu_column) in column.pairs() {
                let strength = mu_row.min(mu_column);
                let k_set = K_RULES[r][c] as usize;
                let w_set = W_O_RULES[r][c] as usize;
                alpha_k[k_set] = alpha_k[k_set].max(strength);
                alpha_w[w_set] = alpha_w[w_set].max(strength);
            }
        }
        TunedGains {
            k: self.k.at(partition_centroid(&alpha_k)),
            w_o: self.w_o.at(partition_centroid(&alpha_w)),
        }
    }

    /// The same inference evaluated plainly: all 49 rules, the centroid summed on `points`
    /// evenly spaced output values (1,001 in the tests). The reference for [`Self::tune`].
    pub fn tune_sampled(&self, e: f64, e_dot: f64, points: usize) -> TunedGains {
        let k_rules = level_indices(&K_RULES);
        let w_rules = level_indices(&W_O_RULES);
        let k_spec = MamdaniSpec {
            column_input: self.e,
            row_input: self.e_dot,
            output: self.k,
            rules: &k_rules,
        };
        let w_spec = MamdaniSpec {
            output: self.w_o,
            rules: &w_rules,
            ..k_spec
        };
        TunedGains {
            k: sampled_centroid(&k_spec, e, e_dot, points),
            w_o: sampled_centroid(&w_spec, e, e_dot, points),
        }
    }

    /// The output ranges `(k_min, k_max)` and `(w_o_min, w_o_max)`.
    pub fn output_ranges(&self) -> ((f64, f64), (f64, f64)) {
        ((self.k.lo, self.k.hi), (self.w_o.lo, self.w_o.hi))
    }

    /// Peak of input set `i` (0 = NB .. 6 = PB) of `e` and of `e_dot`.
    pub fn input_centres(&self, i: usize) -> (f64, f64) {
        (self.e.centre(i), self.e_dot.centre(i))
    }
}

fn level_indices(table: &[[Level; 7]; 7]) -> [[usize; 7]; 7] {
    table.map(|row| row.map(|level| level as usize))
}
