//! The loop's timing and SAFE behaviour, driven by a scripted plant on the mock clock: no
//! process, no shared memory, no sleeping. Each test serves one realtime run with the default
//! config (1 kHz, `stale_after_ticks` 3, `phase_lead_us` 100, `state_wait_us` 500).

use std::cell::{Cell, RefCell};
use std::sync::atomic::{AtomicBool, AtomicU64};

use auvms_ipc::EventWait;
use auvms_runtime::clock::{Clock, MockClock};
use ipc_types::{
    CommandMode, ControlCommand, ControlRequest, ControlResponse, ControlStatus, LawId, PlantState,
    StateFlags, Telemetry, CHANNELS,
};

use super::{Loop, LoopSettings, RunEnd};
use crate::config::DaemonConfig;
use crate::rt::events::EventLog;
use crate::rt::failsafe::SafeCommand;
use crate::rt::io::ControllerIo;
use crate::rt::tick::ControllerTick;
use crate::timing::{RunCounters, RunTiming};

const RUN: u64 = 7;
const PERIOD_NS: u64 = 1_000_000;
/// The plant's tick 0 on the mock clock.
const PLANT_T0_NS: u64 = 1_000_000_000;
/// How long after its tick the plant publishes the state (its wake-up and one step).
const PLANT_DELAY_NS: u64 = 20_000;
/// The default `phase_lead_us`, in ns.
const LEAD_NS: u64 = 100_000;

/// The plant's tick `seq` on the mock clock.
fn plant_tick_ns(seq: u64) -> u64 {
    PLANT_T0_NS + seq * PERIOD_NS
}

/// A plant that publishes the states it is given, each at its `publish_time_ns`, whatever the
/// controller does; it records what the controller publishes.
struct ScriptedPlant<'a> {
    clock: &'a MockClock,
    /// In publishing order.
    states: Vec<PlantState>,
    /// States read so far (each is delivered once, as over iceoryx2).
    read: Cell<usize>,
    /// States whose notification has been consumed.
    drained: Cell<usize>,
    /// The command answering this state takes `STALL_NS` to publish: the host stalled.
    stall_at_state: Option<u64>,
    commands: RefCell<Vec<ControlCommand>>,
    telemetry: RefCell<Vec<Telemetry>>,
    /// Control requests, each sent once the command of its tick is out, oldest first.
    requests: RefCell<Vec<(u64, ControlRequest)>>,
    responses: RefCell<Vec<ControlResponse>>,
    /// How far the clock moves per look at the state service (a spinning loop's poll).
    poll_cost_ns: u64,
    /// Looks at the state service, and blocking waits for the state event, so far.
    polls: Cell<u64>,
    waits: Cell<u64>,
}

/// A stall of three and a half periods.
const STALL_NS: u64 = 3 * PERIOD_NS + PERIOD_NS / 2;

impl<'a> ScriptedPlant<'a> {
    fn new(clock: &'a MockClock, states: Vec<PlantState>) -> Self {
        Self {
            clock,
            states,
            read: Cell::new(0),
            drained: Cell::new(0),
            stall_at_state: None,
            commands: RefCell::new(Vec::new()),
            telemetry: RefCell::new(Vec::new()),
            requests: RefCell::new(Vec::new()),
            responses: RefCell::new(Vec::new()),
            poll_cost_ns: 0,
            polls: Cell::new(0),
            waits: Cell::new(0),
        }
    }

    /// How many states are published by now.
    fn published(&self) -> usize {
        let now = self.clock.now_ns();
        self.states
            .partition_point(|s| s.header.publish_time_ns <= now)
    }
}

impl ControllerIo for ScriptedPlant<'_> {
    fn latest_state(&self) -> Option<PlantState> {
        self.polls.set(self.polls.get() + 1);
        self.clock.advance_ns(self.poll_cost_ns);
        let published = self.published();
        if published > self.read.get() {
            self.read.set(published);
            Some(self.states[published - 1])
        } else {
            None
        }
    }

    fn wait_for_state_until(&self, _clock: &impl Clock, deadline_ns: u64) -> EventWait {
        self.waits.set(self.waits.get() + 1);
        if self.clock.now_ns() >= deadline_ns {
            return EventWait::DeadlineReached;
        }
        let published = self.published();
        if published > self.drained.get() {
            return EventWait::Notified;
        }
        match self.states.get(published) {
            Some(next) if next.header.publish_time_ns <= deadline_ns => {
                self.clock.advance_to_ns(next.header.publish_time_ns);
                EventWait::Notified
            }
            _ => {
                self.clock.advance_to_ns(deadline_ns);
                EventWait::DeadlineReached
            }
        }
    }

    fn drain_state_events(&self) {
        self.drained.set(self.published());
    }

    fn publish_command(&self, command: &ControlCommand) {
        self.commands.borrow_mut().push(*command);
        if self.stall_at_state == Some(command.state_seq)
            && command.mode == CommandMode::Normal as u32
        {
            self.clock.advance_ns(STALL_NS);
        }
    }

    fn publish_telemetry(&self, telemetry: &Telemetry) {
        self.telemetry.borrow_mut().push(*telemetry);
    }

    fn serve_control(&self, mut answer: impl FnMut(&ControlRequest) -> ControlResponse) {
        let last_tick = self.commands.borrow().last().map(|c| c.header.seq);
        let mut requests = self.requests.borrow_mut();
        if let Some(&(tick, request)) = requests.first() {
            if last_tick.is_some_and(|t| t >= tick) {
                requests.remove(0);
                self.responses.borrow_mut().push(answer(&request));
            }
        }
    }
}

/// The mock clock, with the deadlines the loop slept to written down.
struct RecordingClock<'a> {
    clock: &'a MockClock,
    deadlines: RefCell<Vec<u64>>,
}

impl Clock for RecordingClock<'_> {
    fn now_ns(&self) -> u64 {
        self.clock.now_ns()
    }

    fn sleep_until_ns(&self, deadline_ns: u64) -> u64 {
        self.deadlines.borrow_mut().push(deadline_ns);
        self.clock.sleep_until_ns(deadline_ns)
    }
}

/// States `seqs` of a plant at rest, state `seq` published `delay_ns(seq)` after the plant's
/// tick; the last one ends the run.
fn plant_states(
    seqs: impl IntoIterator<Item = u64>,
    delay_ns: impl Fn(u64) -> u64,
) -> Vec<PlantState> {
    let mut states: Vec<PlantState> = seqs
        .into_iter()
        .map(|seq| PlantState::at_rest(RUN, seq, PERIOD_NS, plant_tick_ns(seq) + delay_ns(seq)))
        .collect();
    if let Some(last) = states.last_mut() {
        last.flags |= StateFlags::RUN_END;
    }
    states
}

/// The same delay for every state.
fn steady(_seq: u64) -> u64 {
    PLANT_DELAY_NS
}

/// What one run left behind.
struct Served {
    end: RunEnd,
    counters: RunCounters,
    commands: Vec<ControlCommand>,
    telemetry: Vec<Telemetry>,
    responses: Vec<ControlResponse>,
    /// The deadline of every tick after the first, in order.
    deadlines: Vec<u64>,
}

impl Served {
    /// The command of controller tick `tick`, if it published one.
    fn command_of_tick(&self, tick: u64) -> Option<&ControlCommand> {
        self.commands.iter().find(|c| c.header.seq == tick)
    }
}

fn controller_tick(config: &DaemonConfig) -> ControllerTick {
    super::controller_tick(config).unwrap().0
}

/// Serves the run `plant` publishes, from its first state, the way `serve` does.
fn serve_one_run(plant: &ScriptedPlant, clock: &MockClock) -> Served {
    serve_one_run_with(&DaemonConfig::default(), plant, clock)
}

/// [`serve_one_run`] with `config`.
fn serve_one_run_with(config: &DaemonConfig, plant: &ScriptedPlant, clock: &MockClock) -> Served {
    let recording = RecordingClock {
        clock,
        deadlines: RefCell::new(Vec::new()),
    };
    let stop = AtomicBool::new(false);
    let progress = AtomicU64::new(0);
    let events = EventLog::start().unwrap();
    let mut control = Loop {
        settings: LoopSettings::of(config),
        io: plant,
        clock: &recording,
        stop: &stop,
        tick: controller_tick(config),
        progress: &progress,
        stall_after_ticks: None,
        first_rejection: None,
        latest_rejection: None,
        events: &events,
        law_in_effect: config.controller.kind,
        gains: format!("gains: {}", config.gains_source()),
        external: super::external_setpoint(config),
    };
    clock.advance_to_ns(plant.states[0].header.publish_time_ns);
    let first = control
        .wait_for_new_run(0, "loop-test")
        .unwrap()
        .expect("the plant's first state");
    let mut timing = RunTiming::without_files(PERIOD_NS * 1_000).unwrap();
    let (end, _) = control.run(first, &mut timing, &mut ());
    Served {
        end,
        responses: plant.responses.borrow().clone(),
        counters: *timing.counters(),
        commands: plant.commands.borrow().clone(),
        telemetry: plant.telemetry.borrow().clone(),
        deadlines: recording.deadlines.into_inner(),
    }
}

/// The last state before the plant falls silent, and the first after.
const LAST_BEFORE_GAP: u64 = 20;
const FIRST_AFTER_GAP: u64 = 31;
const LAST_STATE: u64 = 60;

fn plant_with_a_gap() -> Vec<PlantState> {
    plant_states(
        (0..=LAST_BEFORE_GAP).chain(FIRST_AFTER_GAP..=LAST_STATE),
        steady,
    )
}

/// A fail-safe short enough for the gap: DEGRADED for 5 ms, a 2 ms ramp to zero.
const DEGRADED_MS: u64 = 5;
const RAMP_MS: u64 = 2;

fn short_failsafe() -> DaemonConfig {
    let mut config = DaemonConfig::default();
    config.failsafe.degraded_max_ms = DEGRADED_MS;
    config.failsafe.safe_ramp_ms = RAMP_MS;
    config.failsafe.safe_command = SafeCommand::Zero;
    config
}

#[test]
fn the_loop_goes_degraded_after_exactly_stale_after_ticks_then_safe_ramping_to_zero() {
    let stale_after = u64::from(DaemonConfig::default().thresholds.stale_after_ticks);
    let clock = MockClock::default();
    let plant = ScriptedPlant::new(&clock, plant_with_a_gap());
    let served = serve_one_run_with(&short_failsafe(), &plant, &clock);

    assert_eq!(served.end, RunEnd::Completed);
    // Controller tick k answers plant state k while the plant keeps its ticks.
    for tick in LAST_BEFORE_GAP + 1..LAST_BEFORE_GAP + stale_after {
        assert!(
            served.command_of_tick(tick).is_none(),
            "tick {tick}: a command before {stale_after} stale ticks"
        );
    }
    let degraded_from = LAST_BEFORE_GAP + stale_after;
    let safe_from = degraded_from + DEGRADED_MS;
    for tick in degraded_from..safe_from {
        let degraded = served
            .command_of_tick(tick)
            .unwrap_or_else(|| panic!("no command at tick {tick}"));
        assert_eq!(degraded.mode, CommandMode::Degraded as u32, "tick {tick}");
    }
    let ramp: Vec<_> = (safe_from..=safe_from + RAMP_MS)
        .map(|tick| *served.command_of_tick(tick).expect("a SAFE command"))
        .collect();
    assert!(ramp.iter().all(|c| c.mode == CommandMode::Safe as u32));
    let last_degraded = served.command_of_tick(safe_from - 1).unwrap().u;
    assert_eq!(ramp[0].u, last_degraded);
    assert_eq!(ramp[1].u, last_degraded.map(|u| u + (0.0 - u) * 0.5));
    assert_eq!(ramp[2].u, [0.0; CHANNELS]);
    assert_eq!(served.counters.degraded_entries, 1);
    assert_eq!(served.counters.safe_entries, 1);
    assert_eq!(served.counters.degraded_ticks, DEGRADED_MS);
    // One stall of 10 ticks, counted in the bucket up to 10 ms.
    let mut expected = crate::timing::StallEpisodes::default();
    expected.count(FIRST_AFTER_GAP - LAST_BEFORE_GAP - 1, PERIOD_NS);
    assert_eq!(served.counters.stall_episodes, expected);
    assert_eq!(expected.counts[3], 1);
}

#[test]
fn with_the_default_fail_safe_a_10_ms_gap_stays_degraded_and_publishes_finite_commands() {
    let clock = MockClock::default();
    let plant = ScriptedPlant::new(&clock, plant_with_a_gap());
    let served = serve_one_run(&plant, &clock);
    assert_eq!(served.counters.safe_entries, 0);
    assert_eq!(served.counters.degraded_entries, 1);
    assert!(served
        .commands
        .iter()
        .all(|c| c.mode != CommandMode::Safe as u32 && c.u.iter().all(|u| u.is_finite())));
}

#[test]
fn the_loop_leaves_safe_at_the_first_fresh_state() {
    let clock = MockClock::default();
    let plant = ScriptedPlant::new(&clock, plant_with_a_gap());
    let served = serve_one_run_with(&short_failsafe(), &plant, &clock);

    let resumed = served
        .command_of_tick(FIRST_AFTER_GAP)
        .expect("a command answering the first state after the gap");
    assert_eq!(resumed.state_seq, FIRST_AFTER_GAP);
    assert_eq!(resumed.mode, CommandMode::Normal as u32);
    assert!(served
        .commands
        .iter()
        .filter(|c| c.header.seq >= FIRST_AFTER_GAP)
        .all(|c| c.mode == CommandMode::Normal as u32));
    let last = served.telemetry.last().unwrap();
    assert_eq!(last.mode, CommandMode::Normal as u32);
    assert_eq!(served.counters.safe_entries, 1);
    assert_eq!(
        served.counters.stale_ticks,
        FIRST_AFTER_GAP - LAST_BEFORE_GAP - 1
    );
}

#[test]
fn the_deadlines_settle_phase_lead_before_the_plant_s_ticks() {
    /// The first state comes late; a few more come early but not at the tick; state 5 comes
    /// right on the plant's tick, which pins the grid.
    fn delay_ns(seq: u64) -> u64 {
        match seq {
            0 => 400_000,
            1..=4 => 250_000,
            5 => 0,
            _ => 30_000,
        }
    }
    const SETTLED_FROM_TICK: u64 = 6;
    let clock = MockClock::default();
    let plant = ScriptedPlant::new(&clock, plant_states(0..=30, delay_ns));
    let served = serve_one_run(&plant, &clock);

    // Tick k (k >= 1) sleeps to deadlines[k - 1]. Before the estimate settles it is late by
    // the first state's delay.
    assert_eq!(
        served.deadlines[0],
        plant_tick_ns(1) + delay_ns(0) - LEAD_NS
    );
    for (i, &deadline) in served.deadlines.iter().enumerate() {
        let tick = i as u64 + 1;
        if tick >= SETTLED_FROM_TICK {
            assert_eq!(
                deadline,
                plant_tick_ns(tick) - LEAD_NS,
                "tick {tick}: deadline {} ns off the plant's tick less the lead",
                deadline as i64 - (plant_tick_ns(tick) - LEAD_NS) as i64
            );
        }
    }
    assert!(served.commands.iter().all(|c| c.state_seq == c.header.seq));
}

#[test]
fn a_missed_deadline_is_counted_and_followed_by_one_command_per_deadline_not_a_burst() {
    const STALLED_AT: u64 = 10;
    const MISSED: u64 = 3;
    let clock = MockClock::default();
    let mut plant = ScriptedPlant::new(&clock, plant_states(0..=40, steady));
    plant.stall_at_state = Some(STALLED_AT);
    let served = serve_one_run(&plant, &clock);

    let after: Vec<&ControlCommand> = served
        .commands
        .iter()
        .filter(|c| c.state_seq > STALLED_AT)
        .collect();
    // The first command after the stall answers the plant's next tick, on time: nothing is
    // published to catch up with the ticks the stall took.
    let first = after[0];
    assert_eq!(
        (first.state_seq, first.header.publish_time_ns),
        (
            STALLED_AT + MISSED + 1,
            plant_tick_ns(STALLED_AT + MISSED + 1) + PLANT_DELAY_NS
        ),
        "first command after the stall (state, publish time)"
    );
    for pair in after.windows(2) {
        assert_eq!(
            pair[1].header.publish_time_ns - pair[0].header.publish_time_ns,
            PERIOD_NS,
            "commands for states {} and {} are not one period apart",
            pair[0].state_seq,
            pair[1].state_seq
        );
    }
    assert_eq!(served.counters.missed_deadlines, MISSED);
    assert_eq!(served.counters.stale_ticks, 0);
}

#[test]
fn resuming_after_safe_keeps_the_disturbance_estimate_that_a_reset_would_drop() {
    /// Every channel accelerates at this rate with no force applied: the total disturbance
    /// the observers learn is this.
    const ACCELERATION: f64 = 0.5;
    const LAST_BEFORE: u64 = 200;
    const FIRST_AFTER: u64 = 211;
    let accelerating = |seq: u64| -> PlantState {
        let t = seq as f64 * PERIOD_NS as f64 * 1e-9;
        PlantState {
            q: [0.5 * ACCELERATION * t * t; CHANNELS],
            qd: [ACCELERATION * t; CHANNELS],
            ..PlantState::at_rest(RUN, seq, PERIOD_NS, plant_tick_ns(seq) + PLANT_DELAY_NS)
        }
    };
    let mut states: Vec<PlantState> = (0..=LAST_BEFORE)
        .chain(FIRST_AFTER..=FIRST_AFTER + 20)
        .map(accelerating)
        .collect();
    states.last_mut().unwrap().flags |= StateFlags::RUN_END;
    let clock = MockClock::default();
    let plant = ScriptedPlant::new(&clock, states);
    let served = serve_one_run_with(&short_failsafe(), &plant, &clock);
    assert_eq!(served.counters.safe_entries, 1);

    let z3_of_state = |seq: u64| {
        served
            .telemetry
            .iter()
            .find(|t| t.state_seq == seq)
            .map(|t| t.z3)
            .unwrap()
    };
    let before = z3_of_state(LAST_BEFORE);
    let resumed = z3_of_state(FIRST_AFTER);
    let mut reset = controller_tick(&DaemonConfig::default());
    let after_reset = reset
        .on_state(&accelerating(FIRST_AFTER))
        .unwrap()
        .law
        .output
        .diagnostics
        .z3;
    for i in 0..CHANNELS {
        assert!(
            (before[i] - ACCELERATION).abs() < 0.1 * ACCELERATION,
            "channel {i}: the observer learnt {} before the outage, not {ACCELERATION}",
            before[i]
        );
        assert!(
            (resumed[i] - before[i]).abs() < (after_reset[i] - before[i]).abs(),
            "channel {i}: z3 {} before the outage, {} resumed, {} after a reset",
            before[i],
            resumed[i],
            after_reset[i]
        );
        assert!(
            (resumed[i] - before[i]).abs() < 0.1 * ACCELERATION,
            "channel {i}: z3 {} before the outage, {} resumed",
            before[i],
            resumed[i]
        );
    }
}

#[test]
fn an_operator_switches_the_law_mid_run_and_back_without_going_safe() {
    const TICKS: u64 = 400;
    let clock = MockClock::starting_at(0);
    let plant = ScriptedPlant::new(&clock, plant_states(0..TICKS, steady));
    let mut unknown = ControlRequest::switch(2, LawId::Pid);
    unknown.law = 42;
    *plant.requests.borrow_mut() = vec![
        (100, ControlRequest::switch(1, LawId::Pid)),
        (200, unknown),
        (300, ControlRequest::switch(3, LawId::Fsmadrc)),
        (350, ControlRequest::status(4)),
    ];
    let served = serve_one_run(&plant, &clock);
    assert_eq!(served.end, RunEnd::Completed);
    assert_eq!(served.counters.safe_entries, 0);
    let statuses: Vec<u32> = served.responses.iter().map(|r| r.status).collect();
    let (ok, unknown_law) = (ControlStatus::Ok as u32, ControlStatus::UnknownLaw as u32);
    assert_eq!(statuses, [ok, unknown_law, ok, ok]);
    assert_eq!(
        served.responses[1].law,
        LawId::Pid as u32,
        "the refusal changed nothing"
    );
    let law_at = |tick: u64| {
        let t = served
            .telemetry
            .iter()
            .find(|t| t.header.seq == tick)
            .unwrap();
        (LawId::from_u32(t.law).unwrap(), t.law_switches)
    };
    assert_eq!(law_at(100), (LawId::Fsmadrc, 0));
    assert_eq!(law_at(101), (LawId::Pid, 1));
    assert_eq!(law_at(250), (LawId::Pid, 1));
    assert_eq!(law_at(301), (LawId::Fsmadrc, 2));
    let status = &served.responses[3];
    assert_eq!((status.live, status.safe, status.law_switches), (1, 0, 2));
    assert_eq!(status.tick, 350);
}

/// The default config with a state spin of `spin_us` after waking `lead_us` before the plant's
/// tick.
fn spinning(lead_us: u64, spin_us: u64) -> DaemonConfig {
    let mut config = DaemonConfig::default();
    config.thresholds.phase_lead_us = lead_us;
    config.wait.state_spin_us = spin_us;
    config
}

const SPIN_TICKS: u64 = 30;
/// Each poll of the state service moves the mock clock this far.
const POLL_NS: u64 = 1_000;

#[test]
fn a_spin_that_covers_the_state_s_arrival_answers_it_without_the_event_wait() {
    const LEAD_US: u64 = 10;
    const SPIN_US: u64 = 60;
    let clock = MockClock::default();
    let mut plant = ScriptedPlant::new(&clock, plant_states(0..=SPIN_TICKS, steady));
    plant.poll_cost_ns = POLL_NS;
    let served = serve_one_run_with(&spinning(LEAD_US, SPIN_US), &plant, &clock);

    assert_eq!(served.end, RunEnd::Completed);
    assert!(served.commands.iter().all(|c| c.state_seq == c.header.seq));
    // Every state was polled for, none waited for.
    assert_eq!(plant.waits.get(), 0, "blocking waits for the state event");
    // The command goes out within a poll of the state's publish.
    for c in served.commands.iter().filter(|c| c.header.seq >= 2) {
        let state_publish_ns = plant_tick_ns(c.state_seq) + PLANT_DELAY_NS;
        assert!(
            c.header.publish_time_ns - state_publish_ns <= 2 * POLL_NS,
            "tick {}: answered {} ns after the publish",
            c.header.seq,
            c.header.publish_time_ns - state_publish_ns
        );
    }
}

#[test]
fn a_spin_ends_at_state_spin_us_and_the_tick_blocks_on_the_event_for_a_later_state() {
    // The loop wakes 100 us before the plant's tick and the state comes 20 us after it: a
    // 30 us spin ends long before, and the tick waits for the event as without a spin.
    const SPIN_US: u64 = 30;
    let clock = MockClock::default();
    let mut plant = ScriptedPlant::new(&clock, plant_states(0..=SPIN_TICKS, steady));
    plant.poll_cost_ns = POLL_NS;
    let served = serve_one_run_with(&spinning(100, SPIN_US), &plant, &clock);

    assert_eq!(served.end, RunEnd::Completed);
    assert!(served.commands.iter().all(|c| c.state_seq == c.header.seq));
    let scheduled_ticks = SPIN_TICKS;
    assert!(
        plant.waits.get() >= scheduled_ticks,
        "{} waits",
        plant.waits.get()
    );
    // At most one poll per microsecond of the spin, and a few looks around the wait.
    let polls_per_tick = plant.polls.get() / scheduled_ticks;
    assert!(
        polls_per_tick <= SPIN_US + 5,
        "{polls_per_tick} polls per tick for a {SPIN_US} us spin"
    );
}

#[test]
fn a_spin_on_a_clock_that_does_not_move_ends_after_its_poll_count() {
    const SPIN_US: u64 = 30;
    let clock = MockClock::default();
    let plant = ScriptedPlant::new(&clock, plant_states(0..=SPIN_TICKS, steady));
    let served = serve_one_run_with(&spinning(100, SPIN_US), &plant, &clock);

    assert_eq!(served.end, RunEnd::Completed);
    assert!(served.commands.iter().all(|c| c.state_seq == c.header.seq));
    let polls_per_tick = plant.polls.get() / SPIN_TICKS;
    assert!(
        polls_per_tick <= SPIN_US * super::SPIN_POLLS_PER_US + 5,
        "{polls_per_tick} polls per tick"
    );
}
