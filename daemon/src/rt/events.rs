//! What the loop has to say (it went SAFE, it left SAFE), said by another thread
//! ([`auvms_runtime::events`]): the loop posts a plain `Copy` event and never formats or writes
//! a log line itself.

use super::boundary::StateRejection;

/// Why the controller went SAFE.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SafeCause {
    /// No fresh state for this many ticks in a row.
    NoFreshState { ticks: u32 },
    /// The last states were refused; the latest reason.
    Refused(StateRejection),
    /// The law's output was not finite.
    NonFiniteCommand,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LoopEvent {
    SafeEntered {
        run_id: u64,
        tick: u64,
        cause: SafeCause,
    },
    SafeLeft {
        run_id: u64,
        tick: u64,
    },
}

fn log(event: &LoopEvent) {
    match *event {
        LoopEvent::SafeEntered {
            run_id,
            tick,
            cause,
        } => {
            match cause {
                SafeCause::NoFreshState { ticks } => {
                    tracing::warn!("run {run_id} tick {tick}: SAFE (zero force): no fresh state for {ticks} ticks")
                }
                SafeCause::Refused(rejection) => {
                    tracing::warn!(
                        "run {run_id} tick {tick}: SAFE (zero force): states refused ({rejection})"
                    )
                }
                SafeCause::NonFiniteCommand => {
                    tracing::warn!("run {run_id} tick {tick}: SAFE (zero force): the law's output was not finite")
                }
            }
        }
        LoopEvent::SafeLeft { run_id, tick } => {
            tracing::info!(
                "run {run_id} tick {tick}: fresh states again, leaving SAFE (bumpless restart)"
            )
        }
    }
}

/// The daemon's event log: [`LoopEvent`]s logged by a normal-priority thread.
pub struct EventLog(auvms_runtime::events::EventLog<LoopEvent>);

impl EventLog {
    pub fn start() -> std::io::Result<Self> {
        auvms_runtime::events::EventLog::start("loop-events", log).map(Self)
    }

    /// Hands `event` to the logging thread without waiting or allocating (see
    /// [`auvms_runtime::events::EventLog::post`]).
    pub fn post(&self, event: LoopEvent) {
        self.0.post(event);
    }
}
