//! One controller tick, the same for the daemon and every offline runner: a state goes in, a
//! command and the tick's telemetry come out.
//!
//! ```text
//! check:   the state's values (`boundary::check_state_values`)      -> refused: no fresh state
//! restart: reset (run start, after a non-finite command) or resume (after SAFE)
//! step:    the control law (`ControlLaw::step`)
//! guard:   the command, right before it leaves (`boundary::guard_command`)
//! allocate: with a vehicle, the command's vehicle force to thrusts and back to what they
//!          attain (`actuators::ThrustAllocation`), guarded again
//! ```
//!
//! A tick with no fresh state goes to the graded fail-safe instead ([`super::failsafe`]): after
//! `stale_after_ticks` in a row the law runs on its observers' prediction (DEGRADED) for at
//! most `degraded_max_ms`, then the command ramps to the safe command (SAFE). The next fresh
//! state returns bumpless: after DEGRADED the law as it was at the last fresh state steps
//! across the whole gap (as after states the loop missed), after SAFE it resumes.
//!
//! The daemon and the in-process runner both go through [`ControllerTick`], so an in-process
//! run is checked and guarded exactly like a lockstep run over IPC, and its record is the same
//! [`Telemetry`] the daemon publishes ([`telemetry`]).

use auvms_config::ConfigError;
use auvms_control::config::{ControllerConfig, ControllerKind};
use auvms_control::reference::ReferenceSample;
use auvms_control::{InputGainModel, NonFiniteInput};
use auvms_scenario::Scenario;
use ipc_types::{
    ActuatorCommand, CommandMode, ControlCommand, Header, LawId, PlantState, Telemetry, TickTiming,
    CHANNELS,
};

use super::actuators::ThrustAllocation;
use super::boundary::{self, CommandCheck, StateChecks, StateRejection};
use super::failsafe::{FailSafe, FailSafeSettings, SafeCommand, Stale};
use super::law::{self, ControlLaw, LawOutput};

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
    /// After SAFE for want of fresh states within the run: it keeps what it has
    /// learnt of the disturbance and re-seats on the measurement (`Controller::resume`).
    Resume,
    /// At the run's start, or after a non-finite command (the law's own state is suspect):
    /// from scratch, bumpless from the measurement and the force applied last.
    Reset,
}

/// What the latest tick did: the command it published (or holds) and what telemetry reports.
///
/// After a tick without a fresh state it still describes the last fresh state (the telemetry of
/// a stale tick repeats it), with the law's predicted output while DEGRADED and the ramped
/// command once SAFE.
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
    /// The actuators' part of the command (all zero for the ideal actuator).
    pub actuators: ActuatorCommand,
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
            actuators: ActuatorCommand::default(),
        }
    }
}

impl TickOutput {
    pub fn is_safe(&self) -> bool {
        self.mode == CommandMode::Safe
    }
}

/// The controller's side of a tick: state checks, restart handling, the law and the command
/// guard, and the graded fail-safe of ticks without a fresh state. No I/O, no allocation; the
/// time of a tick without a state is the caller's (an explicit clock input).
#[derive(Debug, Clone)]
pub struct ControllerTick {
    law: ControlLaw,
    /// Actuator limits the command is clamped onto (N, N m).
    limits: [f64; CHANNELS],
    checks: StateChecks,
    failsafe: FailSafe,
    /// The nominal model the safe command `hold` is computed on; `None` for `zero`.
    holding: Option<InputGainModel>,
    /// The last fresh state, which DEGRADED predicts from.
    last_state: Option<PlantState>,
    restart: Restart,
    /// A law switch asked for, taken at the next fresh state.
    pending_law: Option<ControllerKind>,
    /// The vehicle's thrust allocation, `None` for the ideal actuator.
    allocation: Option<ThrustAllocation>,
    current: TickOutput,
}

impl ControllerTick {
    /// The law `controller` on `scenario`'s reference, guarded by the scenario's actuator
    /// limits; states must pass `checks`; without them the fail-safe `failsafe` acts, SAFE
    /// ramping to `safe`.
    pub fn new(
        controller: &ControllerConfig,
        scenario: &Scenario,
        checks: StateChecks,
        failsafe: FailSafeSettings,
        safe: SafeCommand,
    ) -> Result<Self, ConfigError> {
        Self::with_law(
            ControlLaw::new(controller, scenario)?,
            controller,
            scenario,
            checks,
            failsafe,
            safe,
        )
    }

    /// [`ControllerTick::new`] around a law built by the caller (another sensing policy).
    pub fn with_law(
        law: ControlLaw,
        controller: &ControllerConfig,
        scenario: &Scenario,
        checks: StateChecks,
        failsafe: FailSafeSettings,
        safe: SafeCommand,
    ) -> Result<Self, ConfigError> {
        let holding = match safe {
            SafeCommand::Hold => Some(law::nominal_model(controller, scenario)?),
            SafeCommand::Zero => None,
        };
        let allocation = ThrustAllocation::for_scenario(scenario, checks.period_ns as f64 * 1e-9)?;
        Ok(Self {
            law,
            limits: controller.effective_limits(&scenario.actuator_limits)?,
            checks,
            failsafe: FailSafe::new(failsafe),
            holding,
            last_state: None,
            restart: Restart::Reset,
            pending_law: None,
            allocation,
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

    /// The reference the law tracks from the next step on, instead of the scenario's
    /// (`reference_source = "external"`; see [`ControlLaw::set_given_reference`]).
    pub fn set_given_reference(&mut self, reference: ReferenceSample) {
        self.law.set_given_reference(Some(reference));
    }

    /// Ticks without a fresh state before DEGRADED.
    pub fn stale_after_ticks(&self) -> u64 {
        u64::from(self.failsafe.settings().stale_after_ticks)
    }

    /// Sets the ticks without a fresh state before DEGRADED (the caller checks the range).
    pub fn set_stale_after_ticks(&mut self, ticks: u32) {
        self.failsafe.set_stale_after_ticks(ticks);
    }

    /// The graded fail-safe: its mode and its count of stale ticks in a row.
    pub fn failsafe(&self) -> &FailSafe {
        &self.failsafe
    }

    /// The latest tick's output.
    pub fn current(&self) -> &TickOutput {
        &self.current
    }

    /// A new run begins: the next fresh state resets the law, and nothing of the last run is
    /// reported.
    pub fn start_run(&mut self) {
        self.restart = Restart::Reset;
        self.failsafe.fresh();
        self.last_state = None;
        if let Some(allocation) = &mut self.allocation {
            allocation.start_run();
        }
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
        // After DEGRADED: the law as it was at the last fresh state (its predictions only
        // made commands); its step on this state predicts and corrects across the whole gap.
        self.law.end_prediction();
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
        self.failsafe.fresh();
        self.last_state = Some(*state);
        let check = boundary::guard_command(&mut law.output.u, &self.limits);
        let actuators = self.allocate(check, state.sim_time_ns, &state.q, &mut law.output.u);
        let mode = if check == CommandCheck::NonFinite {
            self.restart = Restart::Reset;
            self.failsafe.non_finite();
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
            actuators,
        };
        Ok(&self.current)
    }

    /// With a vehicle, allocates the guarded command `u` at simulated time `sim_time_ns` and
    /// configuration `q` (`u` becomes what the thrusters attain, guarded again); nothing for
    /// the ideal actuator or a zeroed non-finite command.
    fn allocate(
        &mut self,
        check: CommandCheck,
        sim_time_ns: u64,
        q: &[f64; CHANNELS],
        u: &mut [f64; CHANNELS],
    ) -> ActuatorCommand {
        match &mut self.allocation {
            Some(allocation) if check != CommandCheck::NonFinite => {
                let actuators = allocation.allocate(sim_time_ns as f64 * 1e-9, q, u);
                boundary::guard_command(u, &self.limits);
                actuators
            }
            _ => ActuatorCommand::default(),
        }
    }

    /// A tick without a fresh state, at `now_ns` (any clock, the same for every tick of a
    /// run). Returns the command to publish, or `None` while the plant holds the last one
    /// (the first `stale_after_ticks - 1` ticks). DEGRADED: the law on its prediction; SAFE:
    /// the ramp to the safe command; each guarded like every command.
    pub fn without_state(&mut self, now_ns: u64) -> Option<&TickOutput> {
        self.current.check = CommandCheck::Passed;
        let last_u = self.current.law.output.u;
        let (q, time_s) = (self.current.q, self.current.sim_time_ns as f64 * 1e-9);
        let holding = self.holding.as_ref();
        let safe = || safe_command(holding, &q, time_s);
        let mut u = match self.failsafe.stale(now_ns, &last_u, safe) {
            Stale::Hold => return None,
            Stale::Predict => {
                let predicted = self
                    .last_state
                    .map(|last| self.law.predict(&last, &last_u, self.checks.period_ns));
                match predicted {
                    Some(Ok(law)) => {
                        self.current.law = law;
                        self.current.mode = CommandMode::Degraded;
                        law.output.u
                    }
                    _ => {
                        self.restart = self.restart.max(Restart::Resume);
                        self.current.mode = CommandMode::Safe;
                        self.failsafe.prediction_failed(now_ns, &last_u, safe)
                    }
                }
            }
            Stale::Command(u) => {
                self.restart = self.restart.max(Restart::Resume);
                self.current.mode = CommandMode::Safe;
                u
            }
        };
        self.current.check = boundary::guard_command(&mut u, &self.limits);
        let (check, time_ns, q) = (self.current.check, self.current.sim_time_ns, self.current.q);
        self.current.actuators = self.allocate(check, time_ns, &q, &mut u);
        self.current.law.output.u = u;
        Some(&self.current)
    }
}

/// The command SAFE ramps to: `hold` on the nominal model at the last measured `q` (and the
/// payload held at `time_s`), or zero.
fn safe_command(
    holding: Option<&InputGainModel>,
    q: &[f64; CHANNELS],
    time_s: f64,
) -> [f64; CHANNELS] {
    holding.map_or([0.0; CHANNELS], |model| model.holding_command(q, time_s))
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
        actuators: out.actuators,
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
        thrusts_n: out.actuators.thrusts_n,
        thruster_count: out.actuators.thruster_count,
        actuator_saturation: out.actuators.saturation,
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
        ControllerKind::CtPid => LawId::CtPid,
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
        LawId::CtPid => ControllerKind::CtPid,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rt::boundary::StateBounds;

    const RUN: u64 = 1;
    const PERIOD_NS: u64 = 1_000_000;
    const STALE_AFTER: u32 = 3;
    const DEGRADED_TICKS: u64 = 4;
    const RAMP_TICKS: u64 = 4;

    fn controller_tick_with(safe: SafeCommand, degraded_ticks: u64) -> ControllerTick {
        let scenario = auvms_scenario::load_scenario("task1").unwrap();
        let checks = StateChecks {
            bounds: StateBounds::default(),
            period_ns: PERIOD_NS,
        };
        let failsafe = FailSafeSettings {
            stale_after_ticks: STALE_AFTER,
            degraded_max_ns: degraded_ticks * PERIOD_NS,
            safe_ramp_ns: RAMP_TICKS * PERIOD_NS,
        };
        ControllerTick::new(
            &ControllerConfig::default(),
            &scenario,
            checks,
            failsafe,
            safe,
        )
        .unwrap()
    }

    fn controller_tick() -> ControllerTick {
        controller_tick_with(SafeCommand::Zero, DEGRADED_TICKS)
    }

    /// State `seq` of a plant gliding slowly from Task I's start (`u_applied` is what it
    /// held over the last period: zero unless a test sets it).
    fn state(seq: u64) -> PlantState {
        let q0 = auvms_scenario::load_scenario("task1").unwrap().initial.q;
        let t = seq as f64 * 1e-3;
        let mut s = PlantState::at_rest(RUN, seq, PERIOD_NS, seq * PERIOD_NS);
        for (i, (q, qd)) in s.q.iter_mut().zip(s.qd.iter_mut()).enumerate() {
            *q = q0[i] + 1e-3 * t * (i + 1) as f64;
            *qd = 1e-3 * (i + 1) as f64;
        }
        s
    }

    /// Steps on states `0..n`; returns the command of the last.
    fn warm_up(tick: &mut ControllerTick, n: u64) -> [f64; CHANNELS] {
        let mut u = [0.0; CHANNELS];
        for seq in 0..n {
            let mut s = state(seq);
            s.u_applied = u;
            u = tick.on_state(&s).unwrap().law.output.u;
        }
        u
    }

    const WARM: u64 = 200;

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
    fn the_first_stale_ticks_publish_nothing() {
        let mut tick = controller_tick();
        warm_up(&mut tick, WARM);
        for k in 1..u64::from(STALE_AFTER) {
            assert!(tick.without_state((WARM + k) * PERIOD_NS).is_none());
        }
        assert_eq!(tick.current().mode, CommandMode::Normal);
    }

    #[test]
    fn degraded_commands_are_the_laws_steps_on_the_prediction() {
        let mut tick = controller_tick();
        let last_u = warm_up(&mut tick, WARM);
        let last = state(WARM - 1);
        // What the law does on the last state, one and two periods on, nothing fresh.
        let mut expected = tick.law().clone();
        let mut held = last;
        held.fresh_mask = 0;
        held.u_applied = last_u;
        let mut predicted = Vec::new();
        for ahead in 1..=2 {
            held.header.seq = last.header.seq + ahead;
            held.sim_time_ns = last.sim_time_ns + ahead * PERIOD_NS;
            let u = expected.step(&held).unwrap().output.u;
            held.u_applied = u;
            predicted.push(u);
        }
        for k in 1..u64::from(STALE_AFTER) {
            tick.without_state((WARM + k) * PERIOD_NS);
        }
        let first = *tick.without_state((WARM + 3) * PERIOD_NS).unwrap();
        assert_eq!(first.mode, CommandMode::Degraded);
        assert_eq!(first.law.output.u, predicted[0]);
        let second = *tick.without_state((WARM + 4) * PERIOD_NS).unwrap();
        assert_eq!(second.law.output.u, predicted[1]);
        assert_ne!(
            second.law.output.u, last_u,
            "the law runs on while DEGRADED"
        );
    }

    #[test]
    fn safe_ramps_from_the_last_degraded_command_to_zero_in_exact_steps() {
        let mut tick = controller_tick();
        warm_up(&mut tick, WARM);
        let stale =
            |tick: &mut ControllerTick, k: u64| tick.without_state((WARM + k) * PERIOD_NS).copied();
        for k in 1..u64::from(STALE_AFTER) {
            stale(&mut tick, k);
        }
        // DEGRADED from the 3rd stale tick for 4 ticks, SAFE from the 7th.
        let mut last_degraded = [0.0; CHANNELS];
        for k in 3..7 {
            let out = stale(&mut tick, k).unwrap();
            assert_eq!(out.mode, CommandMode::Degraded, "stale tick {k}");
            last_degraded = out.law.output.u;
        }
        for (step, k) in (7..=12).enumerate() {
            let out = stale(&mut tick, k).unwrap();
            assert_eq!(out.mode, CommandMode::Safe, "stale tick {k}");
            let fraction = (step as f64 / RAMP_TICKS as f64).min(1.0);
            let expected: [f64; CHANNELS] = if fraction >= 1.0 {
                [0.0; CHANNELS]
            } else {
                std::array::from_fn(|i| last_degraded[i] + (0.0 - last_degraded[i]) * fraction)
            };
            assert_eq!(out.law.output.u, expected, "stale tick {k}");
        }
    }

    #[test]
    fn safe_hold_ramps_to_the_nominal_models_holding_torques() {
        let mut tick = controller_tick_with(SafeCommand::Hold, 0);
        let scenario = auvms_scenario::load_scenario("task1").unwrap();
        let model = law::nominal_model(&ControllerConfig::default(), &scenario).unwrap();
        // 6 s into Task I: the payload is held.
        let seq = 6000;
        let mut s = state(seq);
        s.q[7] = 0.5;
        tick.on_state(&s).unwrap();
        let mut out = *tick.current();
        for k in 1..=u64::from(STALE_AFTER) + RAMP_TICKS {
            out = *tick.without_state((seq + k) * PERIOD_NS).unwrap_or(&out);
        }
        let hold = model.holding_command(&s.q, 6.0);
        assert!(hold[7].abs() > 1.0, "a torque to hold: {hold:?}");
        assert_eq!(out.mode, CommandMode::Safe);
        assert_eq!(out.law.output.u, hold);
    }

    #[test]
    fn a_fresh_state_after_degraded_is_answered_as_if_the_states_had_been_missed() {
        let mut tick = controller_tick();
        let last_u = warm_up(&mut tick, WARM);
        let mut missed = tick.clone();
        for k in 1..=u64::from(STALE_AFTER) + 2 {
            tick.without_state((WARM + k) * PERIOD_NS);
        }
        assert_eq!(tick.current().mode, CommandMode::Degraded);
        // The plant held the last command meanwhile; its next state is 6 periods on.
        let mut next = state(WARM + 5);
        next.u_applied = last_u;
        let back = *tick.on_state(&next).unwrap();
        let expected = *missed.on_state(&next).unwrap();
        assert_eq!(back.mode, CommandMode::Normal);
        assert_eq!(back.law.output, expected.law.output);
        assert_eq!(tick.failsafe().mode(), CommandMode::Normal);
    }

    #[test]
    fn a_fresh_state_after_safe_resumes_the_law_bumpless() {
        let mut tick = controller_tick();
        warm_up(&mut tick, WARM);
        let mut resumed = tick.law().clone();
        let mut k = 1;
        while tick.current().mode != CommandMode::Safe || k < 20 {
            tick.without_state((WARM + k) * PERIOD_NS);
            k += 1;
        }
        let mut next = state(WARM + k);
        next.u_applied = [0.0; CHANNELS];
        let back = *tick.on_state(&next).unwrap();
        resumed.resume(&next);
        let expected = resumed.step(&next).unwrap();
        assert_eq!(back.mode, CommandMode::Normal);
        assert_eq!(back.law.output, expected.output);
    }

    #[test]
    fn a_fresh_state_after_safe_gives_a_normal_command_again() {
        let mut tick = controller_tick();
        tick.on_state(&state(0)).unwrap();
        for k in 1..=30 {
            tick.without_state(k * PERIOD_NS);
        }
        assert!(tick.current().is_safe());
        let out = tick.on_state(&state(31)).unwrap();
        assert_eq!(out.mode, CommandMode::Normal);
        assert_eq!(out.state_seq, 31);
    }

    #[test]
    fn every_command_of_a_long_stall_is_finite() {
        let mut tick = controller_tick_with(SafeCommand::Hold, DEGRADED_TICKS);
        warm_up(&mut tick, WARM);
        for k in 1..2000 {
            if let Some(out) = tick.without_state((WARM + k) * PERIOD_NS) {
                assert!(out.law.output.u.iter().all(|u| u.is_finite()), "tick {k}");
            }
        }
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
