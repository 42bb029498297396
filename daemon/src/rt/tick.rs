//! One controller tick, the same for the daemon and every offline runner: a state goes in, a
//! command and the tick's telemetry come out.
//!
//! ```text
//! check:   the state's values (`boundary::check_state_values`)      -> refused: no fresh state
//! restart: reset (run start, after a non-finite command) or resume (after SAFE)
//! step:    the control law (`ControlLaw::step`)
//! guard:   the command, right before it leaves (`boundary::guard_command`)
//! ```
//!
//! A tick with no fresh state counts towards SAFE instead: after `stale_after_ticks` in a row the
//! command is zero and SAFE, and the next fresh state resumes the law.
//!
//! The daemon and the in-process runner both go through [`ControllerTick`], so an in-process
//! run is checked and guarded exactly like a lockstep run over IPC, and its record is the same
//! [`Telemetry`] the daemon publishes ([`telemetry`]).

use auvms_config::ConfigError;
use auvms_control::config::{ControllerConfig, ControllerKind};
use auvms_control::NonFiniteInput;
use auvms_scenario::Scenario;
use ipc_types::{
    CommandMode, ControlCommand, Header, LawId, PlantState, Telemetry, TickTiming, CHANNELS,
};

use super::boundary::{self, CommandCheck, StateChecks, StateRejection};
use super::law::{ControlLaw, LawOutput};

/// A state whose values passed [`boundary::check_state_values`]: the only kind the law is
/// stepped on. The type makes the order (check, then step) impossible to get wrong.
#[derive(Debug, Clone, Copy)]
pub struct CheckedState(PlantState);

impl CheckedState {
    /// `state`, if its values pass `checks`.
    pub fn check(state: &PlantState, checks: &StateChecks) -> Result<Self, StateRejection> {
        boundary::check_state_values(state, checks)?;
        Ok(Self(*state))
    }

    pub fn state(&self) -> &PlantState {
        &self.0
    }
}

/// Why a tick had no command from the state it was handed.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum Refusal {
    #[error("state refused: {0}")]
    State(#[from] StateRejection),
    #[error("the law refused the state: {0}")]
    Law(#[from] NonFiniteInput),
}

/// How the controller picks up at the next fresh state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Restart {
    /// It carries on stepping.
    No,
    /// After an outage within the run (SAFE for want of fresh states): it keeps what it has
    /// learnt of the disturbance and re-seats on the measurement (`Controller::resume`).
    Resume,
    /// At the run's start, or after a non-finite command (the law's own state is suspect):
    /// from scratch, bumpless from the measurement and the force applied last.
    Reset,
}

/// What the latest tick did: the command it published (or holds) and what telemetry reports.
///
/// After a tick without a fresh state it still describes the last fresh state (the telemetry of
/// a stale tick repeats it), with the command zeroed once the tick went SAFE.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickOutput {
    /// The state answered: sequence number and publish time (echoed in the command).
    pub state_seq: u64,
    pub state_publish_ns: u64,
    pub sim_time_ns: u64,
    pub state_flags: u32,
    /// Measured `q` (m, rad) and `q'` (m/s, rad/s).
    pub q: [f64; CHANNELS],
    pub qd: [f64; CHANNELS],
    /// The plant's true total disturbance (simulation only; units of `q''`).
    pub disturbance_true: [f64; CHANNELS],
    /// The state's fresh-sample mask, and its true `q`, `q'` (simulation only), for telemetry.
    pub fresh_mask: u32,
    pub q_true: [f64; CHANNELS],
    pub qd_true: [f64; CHANNELS],
    /// The reference and the law's output; `law.output.u` is the command as guarded.
    pub law: LawOutput,
    pub mode: CommandMode,
    /// What the guard did to this tick's command (`Passed` when the tick published none).
    pub check: CommandCheck,
    /// The law that computed `law.output`.
    pub kind: ControllerKind,
    /// Law switches that took effect so far in the run.
    pub law_switches: u32,
}

impl Default for TickOutput {
    fn default() -> Self {
        Self {
            state_seq: 0,
            state_publish_ns: 0,
            sim_time_ns: 0,
            state_flags: 0,
            q: [0.0; CHANNELS],
            qd: [0.0; CHANNELS],
            disturbance_true: [0.0; CHANNELS],
            fresh_mask: 0,
            q_true: [0.0; CHANNELS],
            qd_true: [0.0; CHANNELS],
            law: LawOutput::default(),
            mode: CommandMode::Normal,
            check: CommandCheck::Passed,
            kind: ControllerKind::default(),
            law_switches: 0,
        }
    }
}

impl TickOutput {
    pub fn is_safe(&self) -> bool {
        self.mode == CommandMode::Safe
    }
}

/// The controller's side of a tick: state checks, restart handling, the law and the command
/// guard, and the count of ticks without a fresh state that leads to SAFE. No clock, no I/O,
/// no allocation.
#[derive(Debug, Clone)]
pub struct ControllerTick {
    law: ControlLaw,
    /// Actuator limits the command is clamped onto (N, N m).
    limits: [f64; CHANNELS],
    checks: StateChecks,
    /// Ticks without a fresh state, in a row, before the command goes SAFE.
    stale_after: u64,
    restart: Restart,
    stale_in_a_row: u64,
    /// A law switch asked for, taken at the next fresh state.
    pending_law: Option<ControllerKind>,
    current: TickOutput,
}

impl ControllerTick {
    /// The law `controller` on `scenario`'s reference, guarded by the scenario's actuator
    /// limits; states must pass `checks`; SAFE after `stale_after_ticks` ticks without one.
    pub fn new(
        controller: &ControllerConfig,
        scenario: &Scenario,
        checks: StateChecks,
        stale_after_ticks: u32,
    ) -> Result<Self, ConfigError> {
        Self::with_law(
            ControlLaw::new(controller, scenario)?,
            controller,
            scenario,
            checks,
            stale_after_ticks,
        )
    }

    /// [`ControllerTick::new`] around a law built by the caller (another sensing policy).
    pub fn with_law(
        law: ControlLaw,
        controller: &ControllerConfig,
        scenario: &Scenario,
        checks: StateChecks,
        stale_after_ticks: u32,
    ) -> Result<Self, ConfigError> {
        Ok(Self {
            law,
            limits: controller.effective_limits(&scenario.actuator_limits)?,
            checks,
            stale_after: u64::from(stale_after_ticks),
            restart: Restart::Reset,
            stale_in_a_row: 0,
            pending_law: None,
            current: TickOutput {
                kind: controller.kind,
                ..TickOutput::default()
            },
        })
    }

    pub fn law(&self) -> &ControlLaw {
        &self.law
    }

    pub fn checks(&self) -> &StateChecks {
        &self.checks
    }

    /// The law that runs from the next fresh state on (a switch asked for included).
    pub fn next_law(&self) -> ControllerKind {
        self.pending_law.unwrap_or(self.law.kind())
    }

    /// Switches to `kind` at the next fresh state: mid-run bumpless from that state and the
    /// force commanded last ([`ControlLaw::switch_to`]); at a run's start (or between runs) the
    /// run starts with it. Asking for the law that runs cancels a switch not yet taken.
    /// Allocates nothing: every law is built already.
    pub fn switch_law(&mut self, kind: ControllerKind) {
        self.pending_law = (kind != self.law.kind()).then_some(kind);
    }

    /// Ticks without a fresh state before SAFE.
    pub fn stale_after_ticks(&self) -> u64 {
        self.stale_after
    }

    /// Sets the ticks without a fresh state before SAFE (the caller checks the range).
    pub fn set_stale_after_ticks(&mut self, ticks: u32) {
        self.stale_after = u64::from(ticks);
    }

    /// The latest tick's output.
    pub fn current(&self) -> &TickOutput {
        &self.current
    }

    /// A new run begins: the next fresh state resets the law, and nothing of the last run is
    /// reported.
    pub fn start_run(&mut self) {
        self.restart = Restart::Reset;
        self.stale_in_a_row = 0;
        self.current = TickOutput {
            kind: self.law.kind(),
            ..TickOutput::default()
        };
    }

    /// The whole tick on a received state: check its values, then [`ControllerTick::step`].
    /// On a refusal the tick had no fresh state: the caller follows with
    /// [`ControllerTick::without_state`].
    ///
    /// The in-process runner calls this; the daemon calls the two halves apart, checking while it
    /// receives (a refused state does not end its wait for a good one).
    pub fn on_state(&mut self, state: &PlantState) -> Result<&TickOutput, Refusal> {
        let checked = CheckedState::check(state, &self.checks)?;
        Ok(self.step(&checked)?)
    }

    /// Steps the law on a checked state (reset or resumed first when due) and guards the
    /// command: a non-finite command is zeroed and published as SAFE, and the law is reset at
    /// the next state.
    pub fn step(&mut self, checked: &CheckedState) -> Result<&TickOutput, NonFiniteInput> {
        let state = checked.state();
        let mut law_switches = self.current.law_switches;
        match (self.restart, self.pending_law.take()) {
            (Restart::Reset, switch) => {
                if let Some(kind) = switch {
                    self.law.select(kind);
                }
                self.law.reset(state);
            }
            (Restart::Resume, None) => self.law.resume(state),
            // After SAFE the plant applied zero force: the new law continues from that.
            (Restart::Resume, Some(kind)) => {
                self.law.switch_to(kind, state, &state.u_applied);
                law_switches += 1;
            }
            (Restart::No, None) => {}
            (Restart::No, Some(kind)) => {
                self.law.switch_to(kind, state, &self.current.law.output.u);
                law_switches += 1;
            }
        }
        let mut law = self.law.step(state)?;
        self.restart = Restart::No;
        self.stale_in_a_row = 0;
        let check = boundary::guard_command(&mut law.output.u, &self.limits);
        let mode = if check == CommandCheck::NonFinite {
            self.restart = Restart::Reset;
            CommandMode::Safe
        } else {
            CommandMode::Normal
        };
        self.current = TickOutput {
            state_seq: state.header.seq,
            state_publish_ns: state.header.publish_time_ns,
            sim_time_ns: state.sim_time_ns,
            state_flags: state.flags,
            q: state.q,
            qd: state.qd,
            disturbance_true: state.disturbance_true,
            fresh_mask: state.fresh_mask,
            q_true: state.q_true,
            qd_true: state.qd_true,
            law,
            mode,
            check,
            kind: self.law.kind(),
            law_switches,
        };
        Ok(&self.current)
    }

    /// A tick without a fresh state. After `stale_after_ticks` of them in a row, returns the
    /// zero SAFE command to publish (every such tick, until a fresh state comes), and the next
    /// fresh state resumes the law. Before that, `None`: the plant holds the last command,
    /// unless that was already SAFE (a non-finite output), which is repeated.
    pub fn without_state(&mut self) -> Option<&TickOutput> {
        self.stale_in_a_row += 1;
        self.current.check = CommandCheck::Passed;
        if self.stale_in_a_row >= self.stale_after {
            self.restart = self.restart.max(Restart::Resume);
            self.current.law.output.u = [0.0; CHANNELS];
            self.current.mode = CommandMode::Safe;
        }
        if !self.current.is_safe() {
            return None;
        }
        self.current.check = boundary::guard_command(&mut self.current.law.output.u, &self.limits);
        Some(&self.current)
    }
}

/// The command answering `out`: tick `tick` of run `run_id`, stamped `publish_ns`.
pub fn command(run_id: u64, tick: u64, publish_ns: u64, out: &TickOutput) -> ControlCommand {
    ControlCommand {
        header: Header::new::<ControlCommand>(run_id, tick, publish_ns),
        state_seq: out.state_seq,
        state_publish_time_ns: out.state_publish_ns,
        u: out.law.output.u,
        mode: out.mode as u32,
        reserved: 0,
    }
}

/// The telemetry of tick `tick` of run `run_id`, stamped `publish_ns`: what the daemon
/// publishes and what an in-process run records.
pub fn telemetry(
    run_id: u64,
    tick: u64,
    publish_ns: u64,
    out: &TickOutput,
    timing: &TickTiming,
) -> Telemetry {
    let d = &out.law.output.diagnostics;
    let r = &out.law.reference;
    Telemetry {
        header: Header::new::<Telemetry>(run_id, tick, publish_ns),
        state_seq: out.state_seq,
        sim_time_ns: out.sim_time_ns,
        reference_pos: r.pos,
        reference_vel: r.vel,
        reference_acc: r.acc,
        q: out.q,
        qd: out.qd,
        u: out.law.output.u,
        z1: d.z1,
        z2: d.z2,
        z3: d.z3,
        k: d.k,
        w_o: d.w_o,
        disturbance_true: out.disturbance_true,
        timing: *timing,
        mode: out.mode as u32,
        state_flags: out.state_flags,
        law: law_id(out.kind) as u32,
        law_switches: out.law_switches,
        fresh_mask: out.fresh_mask,
        reserved: 0,
        q_true: out.q_true,
        qd_true: out.qd_true,
    }
}

/// The wire's name of a law.
pub fn law_id(kind: ControllerKind) -> LawId {
    match kind {
        ControllerKind::Fsmadrc => LawId::Fsmadrc,
        ControllerKind::Smadrc => LawId::Smadrc,
        ControllerKind::Ladrc => LawId::Ladrc,
        ControllerKind::Pid => LawId::Pid,
        ControllerKind::Cflc => LawId::Cflc,
    }
}

/// The law a wire id names.
pub fn law_kind(id: LawId) -> ControllerKind {
    match id {
        LawId::Fsmadrc => ControllerKind::Fsmadrc,
        LawId::Smadrc => ControllerKind::Smadrc,
        LawId::Ladrc => ControllerKind::Ladrc,
        LawId::Pid => ControllerKind::Pid,
        LawId::Cflc => ControllerKind::Cflc,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rt::boundary::StateBounds;

    const RUN: u64 = 1;
    const PERIOD_NS: u64 = 1_000_000;
    const STALE_AFTER: u32 = 3;

    fn controller_tick() -> ControllerTick {
        let scenario = auvms_scenario::load_scenario("task1").unwrap();
        let checks = StateChecks {
            bounds: StateBounds::default(),
            period_ns: PERIOD_NS,
        };
        ControllerTick::new(&ControllerConfig::default(), &scenario, checks, STALE_AFTER).unwrap()
    }

    fn state(seq: u64) -> PlantState {
        PlantState::at_rest(RUN, seq, PERIOD_NS, 0)
    }

    #[test]
    fn a_state_with_a_nan_is_refused_before_the_law_sees_it() {
        let mut tick = controller_tick();
        let mut bad = state(0);
        bad.qd[2] = f64::NAN;
        assert!(matches!(
            tick.on_state(&bad),
            Err(Refusal::State(StateRejection::NonFinite { .. }))
        ));
        assert_eq!(tick.current(), &TickOutput::default());
    }

    #[test]
    fn the_command_goes_safe_and_zero_on_the_nth_tick_without_a_state() {
        let mut tick = controller_tick();
        tick.on_state(&state(0)).unwrap();
        for _ in 1..STALE_AFTER {
            assert!(tick.without_state().is_none());
        }
        let safe = tick.without_state().expect("a SAFE command");
        assert!(safe.is_safe());
        assert_eq!(safe.law.output.u, [0.0; CHANNELS]);
    }

    #[test]
    fn a_fresh_state_after_safe_gives_a_normal_command_again() {
        let mut tick = controller_tick();
        tick.on_state(&state(0)).unwrap();
        for _ in 0..STALE_AFTER {
            tick.without_state();
        }
        let out = tick.on_state(&state(STALE_AFTER as u64 + 1)).unwrap();
        assert_eq!(out.mode, CommandMode::Normal);
        assert_eq!(out.state_seq, STALE_AFTER as u64 + 1);
    }

    #[test]
    fn telemetry_reports_the_guarded_command_and_the_state_it_answered() {
        let mut tick = controller_tick();
        let out = *tick.on_state(&state(0)).unwrap();
        let sample = telemetry(RUN, 0, 0, &out, &TickTiming::default());
        assert_eq!(sample.u, out.law.output.u);
        assert_eq!(sample.state_seq, 0);
        assert_eq!(sample.mode, CommandMode::Normal as u32);
        assert!(sample.u.iter().all(|u| u.is_finite()));
    }
}
