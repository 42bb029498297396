//! The fuzzy self-tuner of FSMADRC (paper section 3.2, Tables 2 and 3): chooses the sliding
//! gain `k` and the observer bandwidth `w_o` of one channel from the tracking error and its
//! derivative, on the principle "large errors, low gains; small errors, high gains".

use crate::fuzzy::{
    max_of, min_of, partition_centroid, sampled_centroid, three_set_centroids, MamdaniSpec,
    Partition,
};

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
/// Convention: the paper's header reads "k1, e1_dot, e1"; this crate reads **rows as `e_dot`**
/// (NB at the top to PB at the bottom) and **columns as `e`** (NB on the left to PB on the
/// right). Swapping the convention means transposing this one table (and [`W_O_RULES`]); both
/// tables happen to be symmetric under NB<->PB in each axis, but not under transposition.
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

    /// `(k, w_o)` for `e = r - y` and its derivative, with the exact centroid.
    ///
    /// The controller's hot path, nine times a tick: the four rules of the input cell (two
    /// sets per input) fire with `min` of their memberships, each output's three clipping
    /// levels are their `max` per set (formed without data-dependent branches), and both
    /// outputs' centroids come from one four-lane evaluation of the closed form
    /// ([`three_set_centroids`]). Bit for bit the same as [`Self::tune_reference`].
    pub fn tune(&self, e: f64, e_dot: f64) -> TunedGains {
        let column = self.e.fuzzify(e);
        let row = self.e_dot.fuzzify(e_dot);
        let (c, r) = (column.index, row.index);
        let (u, v) = (column.upper, row.upper);
        // Rules (r, c), (r, c + 1), (r + 1, c), (r + 1, c + 1).
        let strength = [
            min_of(1.0 - v, 1.0 - u),
            min_of(1.0 - v, u),
            min_of(v, 1.0 - u),
            min_of(v, u),
        ];
        let alpha_k = aggregate(&strength, &K_MASKS[r][c]);
        let alpha_w = aggregate(&strength, &W_O_MASKS[r][c]);
        let [t_k, t_w] = three_set_centroids(&alpha_k, &alpha_w);
        TunedGains {
            k: self.k.at(t_k),
            w_o: self.w_o.at(t_w),
        }
    }

    /// The same inference written generically: the four rules through the pairs of
    /// [`crate::fuzzy::Fuzzified`], aggregation by indexed `max`, and the N-set centroid
    /// [`partition_centroid`]. The reference [`Self::tune`] is checked against.
    pub fn tune_reference(&self, e: f64, e_dot: f64) -> TunedGains {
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

    /// The gains on the reference (`e = e_dot = 0`), where the loop sits once it tracks.
    pub fn resting(&self) -> TunedGains {
        self.tune(0.0, 0.0)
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

/// Per input cell `(e_dot set r, e set c)` and output: for each of the cell's four rules
/// (in the order of [`FuzzyTuner::tune`]'s strengths), a 0/1 mask over the three output sets
/// marking the rule's set in [`K_RULES`] / [`W_O_RULES`]. Derived from the tables at compile
/// time, so the tables stay the one place the rules live.
type CellMasks = [[[f64; 3]; 4]; 6];

const fn rule_masks(table: &[[Level; 7]; 7]) -> [CellMasks; 6] {
    let mut masks = [[[[0.0; 3]; 4]; 6]; 6];
    let mut r = 0;
    while r < 6 {
        let mut c = 0;
        while c < 6 {
            let sets = [
                table[r][c] as usize,
                table[r][c + 1] as usize,
                table[r + 1][c] as usize,
                table[r + 1][c + 1] as usize,
            ];
            let mut rule = 0;
            while rule < 4 {
                masks[r][c][rule][sets[rule]] = 1.0;
                rule += 1;
            }
            c += 1;
        }
        r += 1;
    }
    masks
}

const K_MASKS: [CellMasks; 6] = rule_masks(&K_RULES);
const W_O_MASKS: [CellMasks; 6] = rule_masks(&W_O_RULES);

/// Max aggregation of four rules' strengths onto three output sets: `alpha_j` is the largest
/// strength of the rules whose output is set `j` (0 when none is). Strengths are in [0, 1] and
/// never NaN (fuzzifying clamps), so `strength * mask` is the strength or +0 exactly, and the
/// max over a balanced tree is the reference's sequential max: no branches, no indexed stores.
#[inline(always)]
fn aggregate(strength: &[f64; 4], masks: &[[f64; 3]; 4]) -> [f64; 3] {
    let mut alpha = [0.0_f64; 3];
    for (j, a) in alpha.iter_mut().enumerate() {
        let fired = |rule: usize| strength[rule] * masks[rule][j];
        *a = max_of(max_of(fired(0), fired(1)), max_of(fired(2), fired(3)));
    }
    alpha
}

fn level_indices(table: &[[Level; 7]; 7]) -> [[usize; 7]; 7] {
    table.map(|row| row.map(|level| level as usize))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn on_the_reference_the_paper_ranges_give_k_12_667_and_w_o_533_33() {
        let gains = FuzzyTuner::default().tune(0.0, 0.0);
        assert!((gains.k - 38.0 / 3.0).abs() < 1e-12, "k = {}", gains.k);
        assert!(
            (gains.w_o - 1600.0 / 3.0).abs() < 1e-9,
            "w_o = {}",
            gains.w_o
        );
    }

    #[test]
    fn large_errors_get_a_low_gain_and_a_high_observer_bandwidth() {
        let tuner = FuzzyTuner::default();
        let small = tuner.tune(0.0, 0.0);
        let large = tuner.tune(0.3, 3.0);
        assert!(
            large.k < small.k && large.w_o > small.w_o,
            "{small:?} {large:?}"
        );
    }

    #[test]
    fn the_hot_path_equals_the_generic_inference_bit_for_bit() {
        let tuner = FuzzyTuner::default();
        for i in -40..=40 {
            for j in -40..=40 {
                let (e, e_dot) = (0.01 * f64::from(i), 0.1 * f64::from(j));
                assert_eq!(tuner.tune(e, e_dot), tuner.tune_reference(e, e_dot));
                // Tables 2 and 3 are symmetric under NB <-> PB in both axes.
                let (a, b) = (tuner.tune(e, e_dot), tuner.tune(-e, -e_dot));
                assert!(
                    (a.k - b.k).abs() < 1e-9 && (a.w_o - b.w_o).abs() < 1e-9,
                    "{a:?} {b:?}"
                );
            }
        }
    }
}
