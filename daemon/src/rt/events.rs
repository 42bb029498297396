//! What the loop has to say (it went SAFE, it left SAFE), said by another thread
//! ([`auvms_runtime::events`]): the loop posts a plain `Copy` event and never formats or writes
//! a log line itself.

use auvms_control::config::ControllerKind;

use super::boundary::StateRejection;

/// A live setting an operator changed, with its new value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Setting {
    StaleAfterTicks(u32),
}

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
    /// An operator asked for another law (`auvms ctl switch`).
    LawRequested {
        run_id: u64,
        tick: u64,
        from: ControllerKind,
        to: ControllerKind,
    },
    /// The law switched (bumpless) at this tick.
    LawSwitched {
        run_id: u64,
        tick: u64,
        from: ControllerKind,
        to: ControllerKind,
    },
    /// An operator changed a live setting (`auvms ctl set`).
    SettingChanged {
        run_id: u64,
        tick: u64,
        setting: Setting,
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
        LoopEvent::LawRequested {
            run_id,
            tick,
            from,
            to,
        } => {
            tracing::info!("run {run_id} tick {tick}: law switch {from} -> {to} requested")
        }
        LoopEvent::LawSwitched {
            run_id,
            tick,
            from,
            to,
        } => tracing::info!("run {run_id} tick {tick}: law switched {from} -> {to} (bumpless)"),
        LoopEvent::SettingChanged {
            run_id,
            tick,
            setting,
        } => match setting {
            Setting::StaleAfterTicks(ticks) => {
                tracing::info!("run {run_id} tick {tick}: stale_after_ticks set to {ticks}")
            }
        },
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
