//! `auvms sweep`: Monte Carlo over the current's seed, the payload mass (+-50%) and the
//! controller's b0 estimates (+-20% per channel), in parallel over all cores, on in-process
//! runs; prints the mean and the 95th percentile of each metric per controller.
//!
//! The mass and b0 factors come from a Halton sequence (one prime base per dimension) rather
//! than a random generator: the same samples every time, and they cover the box more evenly
//! than random draws of the same count.

use ipc_types::CHANNELS;
use serde::Serialize;

use crate::metrics::Metrics;

/// Relative payload-mass range: the mass is scaled by a factor in `[1 - M, 1 + M]`.
pub const PAYLOAD_MASS_SPREAD: f64 = 0.5;
/// Relative b0 error range: each channel's b0 is scaled by a factor in `[1 - B, 1 + B]`.
pub const B0_SPREAD: f64 = 0.2;

/// The first ten primes: one Halton base per sampled dimension (payload mass, nine b0s).
const PRIMES: [u64; 10] = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29];

/// One Monte Carlo sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sample {
    /// Seed of the current's and the disturbance's random processes.
    pub seed: u64,
    /// Scale of every payload's mass.
    pub payload_mass_factor: f64,
    /// Scale of the controller's b0 per channel (its estimate error).
    pub b0_factor: [f64; CHANNELS],
}

/// Radical inverse of `index` in `base`, in [0, 1).
fn halton(mut index: u64, base: u64) -> f64 {
    let mut result = 0.0;
    let mut f = 1.0;
    while index > 0 {
        f /= base as f64;
        result += f * (index % base) as f64;
        index /= base;
    }
    result
}

/// `count` samples; sample j uses seed `base_seed + j` and Halton point j + 1 (point 0 is the
/// all-zero corner).
pub fn samples(count: usize, base_seed: u64) -> Vec<Sample> {
    (0..count as u64)
        .map(|j| {
            let spread =
                |dim: usize, range: f64| 1.0 + range * (2.0 * halton(j + 1, PRIMES[dim]) - 1.0);
            Sample {
                seed: base_seed.wrapping_add(j),
                payload_mass_factor: spread(0, PAYLOAD_MASS_SPREAD),
                b0_factor: std::array::from_fn(|i| spread(i + 1, B0_SPREAD)),
            }
        })
        .collect()
}

/// Mean and 95th percentile of one metric over the samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    pub mean: f64,
    pub p95: f64,
}

impl Spread {
    /// Nearest-rank 95th percentile.
    pub fn of(values: &[f64]) -> Self {
        if values.is_empty() {
            return Self {
                mean: 0.0,
                p95: 0.0,
            };
        }
        let mut sorted = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        let rank = ((0.95 * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
        Self {
            mean: values.iter().sum::<f64>() / values.len() as f64,
            p95: sorted[rank - 1],
        }
    }
}

/// A metric by its `report.json` name, and how to read it.
pub type NamedMetric = (&'static str, fn(&Metrics) -> f64);

/// The metrics summarised by a sweep.
pub const SWEPT_METRICS: [NamedMetric; 8] = [
    ("rms_pos_error_m", |m| m.rms_pos_error_m),
    ("max_pos_error_m", |m| m.max_pos_error_m),
    ("rms_att_error_rad", |m| m.rms_att_error_rad),
    ("rms_joint_error_rad", |m| m.rms_joint_error_rad),
    ("rms_ee_error_m", |m| m.rms_ee_error_m),
    ("energy_j", |m| m.energy_j),
    ("effort_n2s", |m| m.effort_n2s),
    ("saturated_fraction", |m| m.saturated_fraction),
];

/// One controller's sweep result: per metric, mean and p95; plus how many runs diverged.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControllerSweep {
    pub controller: String,
    pub runs: usize,
    pub diverged: usize,
    pub metrics: Vec<(String, Spread)>,
}

/// Summarises the finite runs of one controller.
pub fn summarise(controller: &str, results: &[Option<Metrics>]) -> ControllerSweep {
    let finite: Vec<&Metrics> = results.iter().flatten().collect();
    ControllerSweep {
        controller: controller.into(),
        runs: results.len(),
        diverged: results.len() - finite.len(),
        metrics: SWEPT_METRICS
            .iter()
            .map(|(name, pick)| {
                let values: Vec<f64> = finite.iter().map(|m| pick(m)).collect();
                (name.to_string(), Spread::of(&values))
            })
            .collect(),
    }
}

/// The sweep table in Markdown: one row per controller, `mean / p95` per metric.
pub fn table(sweeps: &[ControllerSweep]) -> String {
    let mut out = String::from("| controller | runs | diverged |");
    for (name, _) in SWEPT_METRICS {
        out.push_str(&format!(" {name} (mean / p95) |"));
    }
    out.push_str("\n|---|---:|---:|");
    out.push_str(&"---:|".repeat(SWEPT_METRICS.len()));
    out.push('\n');
    for s in sweeps {
        out.push_str(&format!(
            "| {} | {} | {} |",
            s.controller, s.runs, s.diverged
        ));
        for (_, spread) in &s.metrics {
            out.push_str(&format!(
                " {} / {} |",
                short(spread.mean),
                short(spread.p95)
            ));
        }
        out.push('\n');
    }
    out
}

fn short(v: f64) -> String {
    if v != 0.0 && (v.abs() >= 1e4 || v.abs() < 1e-3) {
        format!("{v:.3e}")
    } else {
        format!("{v:.4}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn p95_of_one_to_twenty_is_nineteen() {
        let values: Vec<f64> = (1..=20).map(f64::from).collect();
        let spread = Spread::of(&values);
        assert_eq!(spread.p95, 19.0);
        assert_eq!(spread.mean, 10.5);
    }
}
