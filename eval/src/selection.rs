//! Which controllers a command runs.

/// The six controllers, in the order reports list them.
pub const ALL: [&str; 6] = ["fsmadrc", "smadrc", "ladrc", "pid", "cflc", "ctpid"];

/// The ablation of FSMADRC's tuner: FSMADRC's gains with the tuner frozen at its resting
/// output, which is SMADRC with `k` and `w_o` at that output (a run's row, not a law of its own).
pub const FSMADRC_FROZEN: &str = "fsmadrc_frozen";

/// The paper's comparison (section 5): FSMADRC against PID and CFLC.
pub const PAPER: [&str; 3] = ["fsmadrc", "pid", "cflc"];

/// The three laws that have two gain sets: the paper's (untuned) and the shipped (tuned).
pub const WITH_PAPER_GAINS: [&str; 3] = ["fsmadrc", "smadrc", "ladrc"];

/// Which gains a run uses (`--gains`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum GainSet {
    /// The paper's settings for FSMADRC (c = 10, e in [-0.3, 0.3], e_dot in [-3, 3], k in
    /// [1, 15], w_o in [400, 1200]) and the untuned defaults of SMADRC and LADRC; PID and CFLC
    /// have only their tuned gains. Only the gains are the paper's: the input gains stay the
    /// shipped `b0_mode` (`"decoupled"`, through the nominal `M(q)`), not the paper's fixed
    /// b0, so the rows say `(paper gains)`.
    Paper,
    /// The shipped gains (the built-in `gains/tuned.toml`).
    Tuned,
}

/// One run of a comparison: a law with one of its gain sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunEntry {
    pub law: &'static str,
    pub gains: GainSet,
}

/// The suffix of a paper-gains row's label: the gains are the paper's, the rest of the
/// controller (its decoupled input gains) is the shipped one.
const PAPER_SUFFIX: &str = " (paper gains)";

impl RunEntry {
    /// `law` with `gains`, or with its tuned gains if it has no paper set.
    pub fn new(law: &'static str, gains: GainSet) -> Self {
        let gains = if WITH_PAPER_GAINS.contains(&law) {
            gains
        } else {
            GainSet::Tuned
        };
        Self { law, gains }
    }

    /// The report's row name: `fsmadrc`, or `fsmadrc (paper gains)` for the paper's gains.
    pub fn label(&self) -> String {
        match self.gains {
            GainSet::Paper => format!("{}{PAPER_SUFFIX}", self.law),
            GainSet::Tuned => self.law.to_owned(),
        }
    }
}

/// The law a row label names (`fsmadrc (paper gains)` -> `fsmadrc`).
pub fn law_of(label: &str) -> &str {
    label.strip_suffix(PAPER_SUFFIX).unwrap_or(label)
}

/// A row label as a file-name part without spaces (`fsmadrc (paper gains)` ->
/// `fsmadrc_paper_gains`).
pub fn file_stem(label: &str) -> String {
    match label.strip_suffix(PAPER_SUFFIX) {
        Some(law) => format!("{law}_paper_gains"),
        None => label.to_owned(),
    }
}

/// `--controller` on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum ControllerChoice {
    Fsmadrc,
    Smadrc,
    Ladrc,
    Pid,
    Cflc,
    /// The computed-torque PID (PID on accelerations through the nominal model).
    #[cfg_attr(feature = "clap", value(name = "ctpid"))]
    CtPid,
    /// FSMADRC with its tuner frozen at its resting output (SMADRC with FSMADRC's gains).
    #[cfg_attr(feature = "clap", value(name = "fsmadrc_frozen"))]
    FsmadrcFrozen,
    /// FSMADRC, PID and CFLC, as the paper compares them.
    Paper,
    /// All six laws (not the frozen-tuner ablation).
    All,
}

impl ControllerChoice {
    /// The controller names this choice stands for.
    pub fn names(self) -> Vec<&'static str> {
        match self {
            Self::Fsmadrc => vec!["fsmadrc"],
            Self::Smadrc => vec!["smadrc"],
            Self::Ladrc => vec!["ladrc"],
            Self::Pid => vec!["pid"],
            Self::Cflc => vec!["cflc"],
            Self::CtPid => vec!["ctpid"],
            Self::FsmadrcFrozen => vec![FSMADRC_FROZEN],
            Self::Paper => PAPER.to_vec(),
            Self::All => ALL.to_vec(),
        }
    }

    /// The runs this choice stands for with `gains`: `all` runs both sets of FSMADRC, SMADRC
    /// and LADRC (paper first) whatever `gains` says, so its report compares them; every
    /// other choice runs `gains` (PID and CFLC always their tuned gains).
    pub fn entries(self, gains: GainSet) -> Vec<RunEntry> {
        self.names()
            .into_iter()
            .flat_map(|law| match self {
                Self::All if WITH_PAPER_GAINS.contains(&law) => vec![
                    RunEntry::new(law, GainSet::Paper),
                    RunEntry::new(law, GainSet::Tuned),
                ],
                _ => vec![RunEntry::new(law, gains)],
            })
            .collect()
    }
}
