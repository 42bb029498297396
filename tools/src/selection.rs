//! Which controllers a command runs.

/// The five controllers, in the order reports list them.
pub const ALL: [&str; 5] = ["fsmadrc", "smadrc", "ladrc", "pid", "cflc"];

/// The paper's comparison (section 5): FSMADRC against PID and CFLC.
pub const PAPER: [&str; 3] = ["fsmadrc", "pid", "cflc"];

/// `--controller` on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ControllerChoice {
    Fsmadrc,
    Smadrc,
    Ladrc,
    Pid,
    Cflc,
    /// FSMADRC, PID and CFLC, as the paper compares them.
    Paper,
    /// All five.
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
            Self::Paper => PAPER.to_vec(),
            Self::All => ALL.to_vec(),
        }
    }
}
