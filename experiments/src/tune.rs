//! `auvms tune`: derivative-free tuning of a controller's gains on in-process runs, with the
//! one cost of [`auvms_eval::cost`], so that every controller is tuned by the same measure.
//!
//! Gains are tuned per channel group (translation x, y, z; rotation phi, theta, psi; joints
//! th1..th3), which share units and roughly their dynamics: 3 x (gains per channel) unknowns
//! instead of 9 x. The optimiser works on the logarithm of each gain (gains are positive and
//! span decades) as one scale factor per gain and group, starting from the controller's shipped
//! defaults, with Nelder-Mead.
//!
//! Every law is tuned alike: the same cost ([`auvms_eval::cost::tuning_cost`]), the same budget,
//! the same training scenarios (Task I and Task II, the mean of their costs, each on its own seed),
//! so that no law's gains fit one task while another's fit the family. For FSMADRC that is the
//! surface slope `c`, the tuner's input ranges `e_max` and `e_dot_max` (in the channel's own unit)
//! and its output ranges `[k_min, k_max]`, `[w_o_min, w_o_max]`; points that would break their
//! constraints are repaired ([`repair`]) before they run.

use auvms_control::config::{ControllerConfig, ControllerKind};
use ipc_types::CHANNELS;

use crate::nelder_mead::{minimise, Minimum};

/// The channel groups: translation, rotation, joints.
pub const GROUPS: [[usize; 3]; 3] = [[0, 1, 2], [3, 4, 5], [6, 7, 8]];
pub const GROUP_NAMES: [&str; 3] = ["translation", "rotation", "joints"];

/// The largest log scale factor either way: the tuner stays within a factor of 10 of the
/// starting gains. Without the box the optimiser drove gains to extremes that fitted the
/// training runs (sliding gains near 1000, observer bandwidths beyond 5000 rad/s, observer
/// ranges from 3 to 3500 rad/s), which a scenario outside the training set need not forgive.
pub const MAX_LOG_FACTOR: f64 = std::f64::consts::LN_10;

/// Initial simplex step in log space: a factor of e^0.7 = 2 either way.
const LOG_STEP: f64 = 0.7;
/// Stop when the simplex's costs agree to this relative tolerance.
const TOLERANCE: f64 = 1e-4;

/// A gain array of a config section, by name, for reading and writing.
type GainArray = (
    &'static str,
    fn(&ControllerConfig) -> [f64; CHANNELS],
    fn(&mut ControllerConfig) -> &mut [f64; CHANNELS],
);

/// The smallest sliding gain the tuner may choose, 1/s: Theorem 1 asks for `k > 1/2`, and the
/// margin keeps the reaching law clearly convergent.
pub const K_FLOOR: f64 = 0.6;
/// The narrowest output range the tuner may choose: `max >= RANGE_RATIO * min`, so a range
/// never collapses to a point (the config's rule is only `max > min`).
pub const RANGE_RATIO: f64 = 1.05;

/// The gains `auvms tune` adjusts for `kind`.
pub fn tuned_gains(kind: ControllerKind) -> &'static [GainArray] {
    match kind {
        ControllerKind::Pid => &[
            ("kp", |c| c.pid.kp, |c| &mut c.pid.kp),
            ("ki", |c| c.pid.ki, |c| &mut c.pid.ki),
            ("kd", |c| c.pid.kd, |c| &mut c.pid.kd),
        ],
        ControllerKind::Cflc => &[
            ("k_c", |c| c.cflc.k_c, |c| &mut c.cflc.k_c),
            ("e_max", |c| c.cflc.e_max, |c| &mut c.cflc.e_max),
            ("e_dot_max", |c| c.cflc.e_dot_max, |c| &mut c.cflc.e_dot_max),
        ],
        ControllerKind::Smadrc => &[
            ("c", |c| c.smadrc.c, |c| &mut c.smadrc.c),
            ("k", |c| c.smadrc.k, |c| &mut c.smadrc.k),
            ("w_o", |c| c.smadrc.w_o, |c| &mut c.smadrc.w_o),
        ],
        ControllerKind::Ladrc => &[
            ("w_c", |c| c.ladrc.w_c, |c| &mut c.ladrc.w_c),
            ("w_o", |c| c.ladrc.w_o, |c| &mut c.ladrc.w_o),
        ],
        ControllerKind::Fsmadrc => &[
            ("c", |c| c.fsmadrc.c, |c| &mut c.fsmadrc.c),
            ("e_max", |c| c.fsmadrc.e_max, |c| &mut c.fsmadrc.e_max),
            (
                "e_dot_max",
                |c| c.fsmadrc.e_dot_max,
                |c| &mut c.fsmadrc.e_dot_max,
            ),
            ("k_min", |c| c.fsmadrc.k_min, |c| &mut c.fsmadrc.k_min),
            ("k_max", |c| c.fsmadrc.k_max, |c| &mut c.fsmadrc.k_max),
            ("w_o_min", |c| c.fsmadrc.w_o_min, |c| &mut c.fsmadrc.w_o_min),
            ("w_o_max", |c| c.fsmadrc.w_o_max, |c| &mut c.fsmadrc.w_o_max),
        ],
    }
}

/// Makes a point's gains valid, so that every point the optimiser tries runs: sliding gains
/// at least [`K_FLOOR`], each upper range end at least [`RANGE_RATIO`] times its lower end.
pub fn repair(config: &mut ControllerConfig) {
    let f = &mut config.fsmadrc;
    for i in 0..CHANNELS {
        f.k_min[i] = f.k_min[i].max(K_FLOOR);
        f.k_max[i] = f.k_max[i].max(RANGE_RATIO * f.k_min[i]);
        f.w_o_max[i] = f.w_o_max[i].max(RANGE_RATIO * f.w_o_min[i]);
    }
    for k in &mut config.smadrc.k {
        *k = k.max(K_FLOOR);
    }
}

/// The number of unknowns for `kind`: one log scale factor per gain array and channel group.
pub fn dimension(kind: ControllerKind) -> usize {
    tuned_gains(kind).len() * GROUPS.len()
}

/// `base` with each gain array's channels scaled, group by group, by `exp(x)` (each `x`
/// clamped to `+-MAX_LOG_FACTOR`), then [`repair`]ed: the point 0 is `base` itself, and the
/// shape of `base`'s gains across the channels of a group (b0-based defaults differ from
/// channel to channel) is kept.
pub fn from_point(kind: ControllerKind, base: &ControllerConfig, x: &[f64]) -> ControllerConfig {
    let mut config = base.clone();
    let mut factors = x
        .iter()
        .map(|l| l.clamp(-MAX_LOG_FACTOR, MAX_LOG_FACTOR).exp());
    for (_, get, set) in tuned_gains(kind) {
        let values = get(base);
        for group in GROUPS {
            let factor = factors.next().unwrap_or(1.0);
            for &i in &group {
                set(&mut config)[i] = values[i] * factor;
            }
        }
    }
    repair(&mut config);
    config
}

/// Tunes `base`'s gains for its kind; `cost` runs the scenario with a config and scores it.
pub fn tune(
    base: &ControllerConfig,
    budget: usize,
    mut cost: impl FnMut(&ControllerConfig) -> f64,
) -> (ControllerConfig, Minimum) {
    let kind = base.kind;
    let start = vec![0.0; dimension(kind)];
    let step = vec![LOG_STEP; start.len()];
    let minimum = minimise(
        |x| cost(&from_point(kind, base, x)),
        &start,
        &step,
        budget,
        TOLERANCE,
    );
    let mut minimum = minimum;
    for v in &mut minimum.x {
        *v = v.clamp(-MAX_LOG_FACTOR, MAX_LOG_FACTOR);
    }
    (from_point(kind, base, &minimum.x), minimum)
}

/// The tuned gains of `config` as the TOML section of its kind (`[pid]` with `kp = [...]`),
/// the format of the shipped tuned-gains file.
pub fn gains_toml(config: &ControllerConfig) -> String {
    let kind = config.kind;
    let mut out = format!("[{}]\n", kind.name());
    for (name, get, _) in tuned_gains(kind) {
        let values = get(config).map(|v| format!("{v:.6e}"));
        out.push_str(&format!("{name} = [{}]\n", values.join(", ")));
    }
    out
}

/// Replaces (or adds) `config`'s section in the tuned-gains file at `path`, with a comment
/// line `note` above it saying how it was found.
pub fn write_section(
    path: &std::path::Path,
    config: &ControllerConfig,
    note: &str,
) -> std::io::Result<()> {
    let text = std::fs::read_to_string(path)?;
    let header = format!("[{}]", config.kind.name());
    let mut kept = Vec::new();
    let mut skipping = false;
    let lines: Vec<&str> = text.lines().collect();
    for (i, line) in lines.iter().enumerate() {
        let trimmed = line.trim();
        // A section starts at its header; the comment line right above belongs to it.
        let next_is_header = lines.get(i + 1).is_some_and(|l| l.trim() == header);
        if trimmed == header || (trimmed.starts_with("# auvms tune") && next_is_header) {
            skipping = true;
            continue;
        }
        // The skipped section ends at the next header, or at the comment line right above it.
        let next_starts_section = lines.get(i + 1).is_some_and(|l| l.trim().starts_with('['));
        if skipping
            && (trimmed.starts_with('[')
                || (trimmed.starts_with("# auvms tune") && next_starts_section))
        {
            skipping = false;
        }
        if !skipping {
            kept.push(*line);
        }
    }
    let mut out = kept.join("\n").trim_end().to_string();
    out.push_str(&format!("\n\n# {note}\n{}", gains_toml(config)));
    std::fs::write(path, out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use auvms_config::ConfigFile;

    #[test]
    fn the_origin_is_the_base_config_and_a_coordinate_scales_one_group() {
        let base = ControllerConfig::default_for(ControllerKind::Pid);
        assert_eq!(dimension(ControllerKind::Pid), 9);
        assert_eq!(from_point(ControllerKind::Pid, &base, &[0.0; 9]), base);
        // The second coordinate is kp of the rotation group.
        let mut x = [0.0; 9];
        x[1] = 2f64.ln();
        let config = from_point(ControllerKind::Pid, &base, &x);
        for i in 0..CHANNELS {
            let expected = if GROUPS[1].contains(&i) { 2.0 } else { 1.0 };
            assert!((config.pid.kp[i] / base.pid.kp[i] - expected).abs() < 1e-12);
            assert_eq!(config.pid.ki[i], base.pid.ki[i]);
        }
    }

    #[test]
    fn the_gains_toml_parses_as_a_controller_config() {
        let config = ControllerConfig::default_for(ControllerKind::Cflc);
        let text = format!("kind = \"cflc\"\n{}", gains_toml(&config));
        let parsed =
            ControllerConfig::from_toml_str(&text, std::path::Path::new("t.toml")).unwrap();
        assert!((parsed.cflc.k_c[0] / config.cflc.k_c[0] - 1.0).abs() < 1e-5);
    }

    #[test]
    fn every_point_of_the_fsmadrc_space_is_a_valid_config() {
        let base = ControllerConfig::default_for(ControllerKind::Fsmadrc).with_paper_gains();
        assert_eq!(dimension(ControllerKind::Fsmadrc), 21);
        // k_min scaled far down and past k_max, w_o_min past w_o_max.
        let mut x = [0.0; 21];
        for g in 0..3 {
            x[9 + g] = 5.0; // k_min x 148: above k_max = 15
            x[15 + g] = 2.0; // w_o_min x 7.4: above w_o_max = 1200
        }
        x[9] = -5.0; // translation k_min x 0.0067: below 1/2
        let config = from_point(ControllerKind::Fsmadrc, &base, &x);
        config.validate().expect("repaired point is valid");
        let f = &config.fsmadrc;
        for i in 0..CHANNELS {
            assert!(f.k_min[i] >= K_FLOOR, "channel {i}: k_min {}", f.k_min[i]);
            assert!(f.k_max[i] >= RANGE_RATIO * f.k_min[i] * (1.0 - 1e-12));
            assert!(f.w_o_max[i] >= RANGE_RATIO * f.w_o_min[i] * (1.0 - 1e-12));
        }
        // No factor beyond ten either way.
        let mut far = [0.0; 21];
        far[0] = 9.0;
        let config = from_point(ControllerKind::Fsmadrc, &base, &far);
        assert!((config.fsmadrc.c[0] / base.fsmadrc.c[0] - 10.0).abs() < 1e-9);
        // A point inside the constraints is left as it is.
        let mut inside = [0.0; 21];
        inside[0] = 0.5;
        let config = from_point(ControllerKind::Fsmadrc, &base, &inside);
        assert!((config.fsmadrc.c[0] / base.fsmadrc.c[0] - 0.5f64.exp()).abs() < 1e-12);
        assert_eq!(config.fsmadrc.k_min, base.fsmadrc.k_min);
    }

    #[test]
    fn a_written_fsmadrc_section_is_read_back_as_the_shipped_sections_read_it() {
        let base = ControllerConfig::default_for(ControllerKind::Fsmadrc).with_paper_gains();
        let mut x = [0.0; 21];
        x[3] = 0.3;
        let tuned = from_point(ControllerKind::Fsmadrc, &base, &x);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("tuned.toml");
        std::fs::write(&path, auvms_control::config::TUNED_TOML).unwrap();
        write_section(&path, &tuned, "auvms tune test").unwrap();
        write_section(&path, &tuned, "auvms tune test, again").unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.matches("[fsmadrc]").count(), 1, "{text}");
        let sections: auvms_control::config::TunedSections = toml::from_str(&text).unwrap();
        let read = sections.fsmadrc.expect("fsmadrc section");
        for i in 0..CHANNELS {
            assert!((read.e_max[i] / tuned.fsmadrc.e_max[i] - 1.0).abs() < 1e-6);
        }
        assert!(
            sections.pid.is_some() && sections.cflc.is_some(),
            "others kept"
        );
    }

    #[test]
    fn rewriting_a_section_keeps_the_note_of_the_section_after_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("tuned.toml");
        let text = "# header\n\n# auvms tune pid note\n[pid]\nkp = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\n\n# auvms tune cflc note\n[cflc]\nk_c = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\n";
        std::fs::write(&path, text).unwrap();
        let pid = ControllerConfig::default_for(ControllerKind::Pid);
        write_section(&path, &pid, "auvms tune pid, again").unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("# auvms tune cflc note\n[cflc]"), "{text}");
        assert!(!text.contains("auvms tune pid note"), "{text}");
        assert_eq!(text.matches("[pid]").count(), 1, "{text}");
    }
}
