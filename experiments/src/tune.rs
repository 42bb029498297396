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

use std::path::{Path, PathBuf};

use auvms_control::config::{ControllerConfig, ControllerKind, LawGains};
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
        ControllerKind::CtPid => &[
            ("kp", |c| c.ctpid.kp, |c| &mut c.ctpid.kp),
            ("ki", |c| c.ctpid.ki, |c| &mut c.ctpid.ki),
            ("kd", |c| c.ctpid.kd, |c| &mut c.ctpid.kd),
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

/// The computed-torque PID's margin on the Routh-Hurwitz condition of its nominal error
/// dynamics `e^(3) + kd e'' + kp e' + ki e = 0`: stable for `kd kp > ki`; the tuner keeps
/// `ki <= kd kp / HURWITZ_MARGIN`, as it keeps FSMADRC's `k` above Theorem 1's 1/2 by
/// [`K_FLOOR`] (a 15 s training run does not see a slowly growing oscillation).
pub const HURWITZ_MARGIN: f64 = 1.2;

/// Makes a point's gains valid, so that every point the optimiser tries runs: sliding gains
/// at least [`K_FLOOR`], each upper range end at least [`RANGE_RATIO`] times its lower end,
/// the computed-torque PID's integral gain within [`HURWITZ_MARGIN`] of stability.
pub fn repair(config: &mut ControllerConfig) {
    let ct = &mut config.ctpid;
    for i in 0..CHANNELS {
        ct.ki[i] = ct.ki[i].min(ct.kd[i] * ct.kp[i] / HURWITZ_MARGIN);
    }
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

/// `config`'s gains section of its kind (`[pid]` with every key), as a gains file holds it.
pub fn section_toml(config: &ControllerConfig) -> Result<String, toml::ser::Error> {
    let name = config.kind.name();
    let mut sections = toml::Table::try_from(config.gains())?;
    let mut out = toml::Table::new();
    if let Some(section) = sections.remove(name) {
        out.insert(name.to_owned(), section);
    }
    toml::to_string(&out)
}

/// Why a gains file could not be written.
#[derive(Debug, thiserror::Error)]
pub enum GainsFileError {
    #[error("--write {path}: allowed: a .toml file (a gains file)")]
    NotToml { path: PathBuf },
    #[error("{path}: cannot serialise the gains: {source}")]
    Serialise {
        path: PathBuf,
        source: toml::ser::Error,
    },
    #[error("{path}: cannot write: {source}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// Refuses a gains file path that is not a `.toml` file: a gains file is data, never source.
pub fn check_gains_path(path: &Path) -> Result<(), GainsFileError> {
    if path.extension().is_some_and(|e| e == "toml") {
        Ok(())
    } else {
        Err(GainsFileError::NotToml {
            path: path.to_owned(),
        })
    }
}

/// Writes `gains` as a gains file (the form of `gains/tuned.toml`) to `path`, a `.toml` file
/// ([`check_gains_path`]), with `notes` as its comment lines.
pub fn write_gains(path: &Path, gains: &LawGains, notes: &[String]) -> Result<(), GainsFileError> {
    check_gains_path(path)?;
    let text = gains
        .to_file_text(notes)
        .map_err(|source| GainsFileError::Serialise {
            path: path.to_owned(),
            source,
        })?;
    std::fs::write(path, text).map_err(|source| GainsFileError::Write {
        path: path.to_owned(),
        source,
    })
}
