//! What the loop has to say (it went DEGRADED or SAFE, it recovered, a law switched), said by
//! another thread ([`auvms_runtime::events`]): the loop posts a plain `Copy` event and never
//! formats or writes a log line itself. The log is rate limited: one line a second per kind
//! at most, with the count of the events it stands for, so a host that stalls every few
//! milliseconds does not grow the log by a line per stall.

use auvms_control::config::ControllerKind;
use ipc_types::CommandMode;

use super::boundary::StateRejection;
use super::external::ReferenceRejection;

/// A live setting an operator changed, with its new value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Setting {
    StaleAfterTicks(u32),
}

/// Why the controller went DEGRADED or SAFE.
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
    /// The law runs on its prediction.
    DegradedEntered {
        run_id: u64,
        tick: u64,
        cause: SafeCause,
    },
    /// The command ramps to the safe command.
    SafeEntered {
        run_id: u64,
        tick: u64,
        cause: SafeCause,
    },
    /// Fresh states again: NORMAL from `from`, bumpless.
    Recovered {
        run_id: u64,
        tick: u64,
        from: CommandMode,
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
    /// An external reference was refused; the last good one is held.
    ReferenceRefused {
        run_id: u64,
        tick: u64,
        why: ReferenceRejection,
    },
    /// An external reference came older than `stale_after_ms` and was dropped.
    ReferenceLate { run_id: u64, tick: u64, age_ms: u64 },
    /// No external reference accepted for `stale_after_ms`: the last one is held.
    ReferenceStale {
        run_id: u64,
        tick: u64,
        after_ms: u64,
    },
}

/// The kind of `event`, the unit of the log's rate limit: a transition with its cause, so
/// that a rare cause is not hidden behind a frequent one.
fn kind(event: &LoopEvent) -> &'static str {
    let by_cause = |cause: &SafeCause, kinds: [&'static str; 3]| match cause {
        SafeCause::NoFreshState { .. } => kinds[0],
        SafeCause::Refused(_) => kinds[1],
        SafeCause::NonFiniteCommand => kinds[2],
    };
    match event {
        LoopEvent::DegradedEntered { cause, .. } => by_cause(
            cause,
            [
                "degraded: no state",
                "degraded: refused",
                "degraded: non-finite",
            ],
        ),
        LoopEvent::SafeEntered { cause, .. } => by_cause(
            cause,
            ["safe: no state", "safe: refused", "safe: non-finite"],
        ),
        LoopEvent::Recovered { from, .. } => match from {
            CommandMode::Safe => "recovered from safe",
            _ => "recovered from degraded",
        },
        LoopEvent::LawRequested { .. } => "law requested",
        LoopEvent::LawSwitched { .. } => "law switched",
        LoopEvent::SettingChanged { .. } => "setting",
        LoopEvent::ReferenceRefused { .. } => "reference refused",
        LoopEvent::ReferenceLate { .. } => "reference late",
        LoopEvent::ReferenceStale { .. } => "reference stale",
    }
}

fn cause_text(cause: SafeCause) -> String {
    match cause {
        SafeCause::NoFreshState { ticks } => format!("no fresh state for {ticks} ticks"),
        SafeCause::Refused(rejection) => format!("states refused ({rejection})"),
        SafeCause::NonFiniteCommand => "the law's output was not finite".to_owned(),
    }
}

/// `event`'s line; `others` more of its kind came since its kind's last line.
fn log(event: &LoopEvent, others: u64) {
    let more = if others > 0 {
        format!(" (and {others} more like it since the last such line)")
    } else {
        String::new()
    };
    match *event {
        LoopEvent::DegradedEntered {
            run_id,
            tick,
            cause,
        } => tracing::warn!(
            "run {run_id} tick {tick}: DEGRADED (the law on its prediction): {}{more}",
            cause_text(cause)
        ),
        LoopEvent::SafeEntered {
            run_id,
            tick,
            cause,
        } => tracing::warn!(
            "run {run_id} tick {tick}: SAFE (ramping to the safe command): {}{more}",
            cause_text(cause)
        ),
        LoopEvent::Recovered { run_id, tick, from } => tracing::info!(
            "run {run_id} tick {tick}: fresh states again, leaving {} (bumpless){more}",
            from.name()
        ),
        LoopEvent::ReferenceRefused { run_id, tick, why } => tracing::warn!(
            "run {run_id} tick {tick}: external reference refused ({why}), holding the last \
             good one{more}"
        ),
        LoopEvent::ReferenceLate {
            run_id,
            tick,
            age_ms,
        } => tracing::warn!(
            "run {run_id} tick {tick}: external reference {age_ms} ms old when it came, \
             dropped{more}"
        ),
        LoopEvent::ReferenceStale {
            run_id,
            tick,
            after_ms,
        } => tracing::warn!(
            "run {run_id} tick {tick}: no external reference for {after_ms} ms, holding the \
             last one{more}"
        ),
        other => log_operator(&other, &more),
    }
}

/// The lines of what an operator did (`auvms ctl`).
fn log_operator(event: &LoopEvent, more: &str) {
    match *event {
        LoopEvent::LawRequested {
            run_id,
            tick,
            from,
            to,
        } => {
            tracing::info!("run {run_id} tick {tick}: law switch {from} -> {to} requested{more}")
        }
        LoopEvent::LawSwitched {
            run_id,
            tick,
            from,
            to,
        } => {
            tracing::info!("run {run_id} tick {tick}: law switched {from} -> {to} (bumpless){more}")
        }
        LoopEvent::SettingChanged {
            run_id,
            tick,
            setting,
        } => match setting {
            Setting::StaleAfterTicks(ticks) => {
                tracing::info!("run {run_id} tick {tick}: stale_after_ticks set to {ticks}{more}")
            }
        },
        _ => {}
    }
}

/// The daemon's event log: [`LoopEvent`]s logged by a normal-priority thread.
pub struct EventLog(auvms_runtime::events::EventLog<LoopEvent>);

impl EventLog {
    pub fn start() -> std::io::Result<Self> {
        auvms_runtime::events::EventLog::start_rate_limited("loop-events", kind, log).map(Self)
    }

    /// Hands `event` to the logging thread without waiting or allocating (see
    /// [`auvms_runtime::events::EventLog::post`]).
    pub fn post(&self, event: LoopEvent) {
        self.0.post(event);
    }
}
