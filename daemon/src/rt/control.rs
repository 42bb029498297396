//! The answers to the control service (`auvms ctl`): status, a law switch, a live setting.
//!
//! Called by the loop once per tick after the command is out, and while it idles between runs.
//! Nothing here allocates, formats or logs: a request changes the tick (the law it switches to,
//! a setting) and the answer is a fixed-size [`ControlResponse`]; what the operator changed is
//! posted to the event log as a [`LoopEvent`].

use auvms_control::config::ControllerKind;
use ipc_types::control::fixed_text;
use ipc_types::{ControlOp, ControlRequest, ControlResponse, ControlStatus, Header, LawId};

use super::events::{LoopEvent, Setting};
use super::tick::{law_id, law_kind, ControllerTick};
use crate::timing::RunCounters;

/// The settings an operator may change on a running controller, with their ranges (those of
/// the daemon's config file).
///
/// | key | what | range |
/// |---|---|---|
/// | `stale_after_ticks` | ticks without a fresh state before DEGRADED | 1 to 1000 |
pub const LIVE_SETTINGS: &str = "stale_after_ticks (1 to 1000)";

/// Where the loop stands, for the status part of an answer.
#[derive(Debug, Clone, Copy)]
pub struct Standing<'a> {
    /// The run served, `None` between runs.
    pub run_id: Option<u64>,
    pub tick: u64,
    pub counters: &'a RunCounters,
    /// Where the laws' gains came from (`gains: paper (...)`), the answer's message to a
    /// status request: set at start-up, the same for every law the operator may switch to.
    pub gains: &'a str,
}

/// What a request did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Change {
    Nothing,
    /// A switch to this law is due at the next fresh state.
    Law {
        from: ControllerKind,
        to: ControllerKind,
    },
    /// `stale_after_ticks` is now this.
    StaleAfterTicks(u32),
}

impl Change {
    /// The event to log, if anything changed.
    pub fn event(self, standing: &Standing) -> Option<LoopEvent> {
        let (run_id, tick) = (standing.run_id.unwrap_or(0), standing.tick);
        match self {
            Self::Nothing => None,
            Self::Law { from, to } => Some(LoopEvent::LawRequested {
                run_id,
                tick,
                from,
                to,
            }),
            Self::StaleAfterTicks(ticks) => Some(LoopEvent::SettingChanged {
                run_id,
                tick,
                setting: Setting::StaleAfterTicks(ticks),
            }),
        }
    }
}

/// Answers `request`, changing `tick` as it asks. A request that is refused changes nothing.
pub fn answer(
    request: &ControlRequest,
    tick: &mut ControllerTick,
    standing: &Standing,
) -> (ControlResponse, Change) {
    let (status, change, message) = apply(request, tick, standing.gains);
    let out = tick.current();
    let c = standing.counters;
    let mut response = ControlResponse {
        header: Header::new::<ControlResponse>(standing.run_id.unwrap_or(0), request.header.seq, 0),
        status: status as u32,
        law: law_id(tick.next_law()) as u32,
        live: u32::from(standing.run_id.is_some()),
        safe: u32::from(out.is_safe()),
        tick: standing.tick,
        law_switches: u64::from(out.law_switches),
        stale_after_ticks: tick.stale_after_ticks(),
        ticks: c.ticks,
        missed_deadlines: c.missed_deadlines,
        stale_ticks: c.stale_ticks,
        safe_ticks: c.safe_ticks,
        safe_entries: c.safe_entries,
        rejected_states: c.rejected_states,
        clamped_commands: c.clamped_commands,
        non_finite_commands: c.non_finite_commands,
        ..ControlResponse::default()
    };
    response.message = fixed_text(message);
    (response, change)
}

fn apply<'a>(
    request: &ControlRequest,
    tick: &mut ControllerTick,
    gains: &'a str,
) -> (ControlStatus, Change, &'a str) {
    if request.header.check::<ControlRequest>().is_err() {
        return (
            ControlStatus::BadRequest,
            Change::Nothing,
            "the request's header is of another protocol version or size; nothing changed",
        );
    }
    match ControlOp::from_u32(request.op) {
        Some(ControlOp::Status) => (ControlStatus::Ok, Change::Nothing, gains),
        Some(ControlOp::Switch) => match LawId::from_u32(request.law) {
            Some(id) => {
                let (from, to) = (tick.next_law(), law_kind(id));
                tick.switch_law(to);
                if from == to {
                    (ControlStatus::Ok, Change::Nothing, "that law runs already")
                } else {
                    (
                        ControlStatus::Ok,
                        Change::Law { from, to },
                        "switching at the next fresh state (bumpless)",
                    )
                }
            }
            None => (
                ControlStatus::UnknownLaw,
                Change::Nothing,
                "unknown law (allowed: fsmadrc, smadrc, ladrc, pid, cflc); nothing changed",
            ),
        },
        Some(ControlOp::Set) => set(request, tick),
        None => (
            ControlStatus::BadRequest,
            Change::Nothing,
            "unknown operation (allowed: status, switch, set); nothing changed",
        ),
    }
}

fn set(
    request: &ControlRequest,
    tick: &mut ControllerTick,
) -> (ControlStatus, Change, &'static str) {
    match ipc_types::control::text_of(&request.key) {
        "stale_after_ticks" => {
            let value = request.value;
            if value.is_finite() && value.fract() == 0.0 && (1.0..=1000.0).contains(&value) {
                let ticks = value as u32;
                tick.set_stale_after_ticks(ticks);
                (ControlStatus::Ok, Change::StaleAfterTicks(ticks), "")
            } else {
                (
                    ControlStatus::BadValue,
                    Change::Nothing,
                    "stale_after_ticks must be a whole number from 1 to 1000; nothing changed",
                )
            }
        }
        _ => (
            ControlStatus::UnknownKey,
            Change::Nothing,
            "unknown setting (allowed: stale_after_ticks (1 to 1000)); nothing changed",
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rt::boundary::{StateBounds, StateChecks};
    use auvms_control::config::ControllerConfig;

    fn controller_tick() -> ControllerTick {
        let scenario = auvms_scenario::load_scenario("task1").unwrap();
        let checks = StateChecks {
            bounds: StateBounds::default(),
            period_ns: 1_000_000,
        };
        let config = crate::config::DaemonConfig::default();
        ControllerTick::new(
            &ControllerConfig::default(),
            &scenario,
            checks,
            config.failsafe_settings(),
            config.failsafe.safe_command,
        )
        .unwrap()
    }

    fn ask(tick: &mut ControllerTick, request: ControlRequest) -> (ControlResponse, Change) {
        let counters = RunCounters::default();
        let standing = Standing {
            run_id: Some(5),
            tick: 10,
            counters: &counters,
            gains: "gains: paper",
        };
        answer(&request, tick, &standing)
    }

    #[test]
    fn a_switch_is_taken_and_reported() {
        let mut tick = controller_tick();
        let (response, change) = ask(&mut tick, ControlRequest::switch(1, LawId::Pid));
        assert_eq!(response.status, ControlStatus::Ok as u32);
        assert_eq!(response.law, LawId::Pid as u32);
        assert_eq!(
            change,
            Change::Law {
                from: ControllerKind::Fsmadrc,
                to: ControllerKind::Pid
            }
        );
        assert_eq!(tick.next_law(), ControllerKind::Pid);
    }

    #[test]
    fn an_unknown_law_is_refused_and_changes_nothing() {
        let mut tick = controller_tick();
        let mut request = ControlRequest::switch(1, LawId::Pid);
        request.law = 99;
        let (response, change) = ask(&mut tick, request);
        assert_eq!(response.status, ControlStatus::UnknownLaw as u32);
        assert!(response
            .message()
            .contains("fsmadrc, smadrc, ladrc, pid, cflc"));
        assert_eq!(change, Change::Nothing);
        assert_eq!(tick.next_law(), ControllerKind::Fsmadrc);
    }

    #[test]
    fn an_unknown_key_is_refused_naming_the_allowed_ones() {
        let mut tick = controller_tick();
        let (response, change) = ask(&mut tick, ControlRequest::set(1, "gain", 2.0));
        assert_eq!(response.status, ControlStatus::UnknownKey as u32);
        assert!(response.message().contains("stale_after_ticks"));
        assert_eq!(change, Change::Nothing);
    }

    #[test]
    fn a_setting_out_of_range_is_refused_and_one_in_range_is_set() {
        let mut tick = controller_tick();
        let (response, _) = ask(&mut tick, ControlRequest::set(1, "stale_after_ticks", 0.0));
        assert_eq!(response.status, ControlStatus::BadValue as u32);
        assert_eq!(tick.stale_after_ticks(), 3);
        let (response, change) = ask(&mut tick, ControlRequest::set(2, "stale_after_ticks", 7.0));
        assert_eq!(response.status, ControlStatus::Ok as u32);
        assert_eq!(change, Change::StaleAfterTicks(7));
        assert_eq!(response.stale_after_ticks, 7);
        assert_eq!(tick.stale_after_ticks(), 7);
    }
}
