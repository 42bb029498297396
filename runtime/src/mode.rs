//! How the plant and the controller pace each other (docs/timing.md, "Modes").

use serde::{Deserialize, Serialize};

/// The pacing of a run over IPC.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LoopMode {
    /// Each process keeps its own absolute 1 kHz schedule; the plant holds the last command
    /// (zero-order hold). The mode the latency figures come from.
    #[default]
    Realtime,
    /// No sleeping: the plant publishes state k and waits for command k. Deterministic, as
    /// fast as the two processes go.
    Lockstep,
}

impl LoopMode {
    pub fn name(self) -> &'static str {
        match self {
            Self::Realtime => "realtime",
            Self::Lockstep => "lockstep",
        }
    }
}

impl std::fmt::Display for LoopMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for LoopMode {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "realtime" => Ok(Self::Realtime),
            "lockstep" => Ok(Self::Lockstep),
            other => Err(format!(
                "unknown mode {other:?} (allowed: realtime, lockstep)"
            )),
        }
    }
}
