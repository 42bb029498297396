//! The controller daemon's loop, top to bottom: set-up, then run after run of
//!
//! ```text
//! every tick:
//!     wake:     realtime: sleep to the tick's absolute deadline (clock_nanosleep TIMER_ABSTIME);
//!               the deadlines lie on the plant's tick grid, `phase_lead_us` ahead of it
//!     receive:  the newest state; if it is not there yet, poll for it for at most
//!               `[wait] state_spin_us` (lockstep: `lockstep_spin_us`; 0: no spin), then block on the state event until it comes or `state_wait_us`
//!               past the plant's tick (lockstep: until `plant_silent_ms`). A state is refused (and counted) when its header, run id,
//!               sequence number or values are wrong, or its simulated time is off the
//!               controller's period grid (`boundary::check_state_values`); a refused state is
//!               no fresh state
//!     step:     the tick (`tick::ControllerTick`, the same one the in-process runner runs): the
//!               control law on the fresh state (reset first when the run starts or after a
//!               non-finite command; resumed, keeping its disturbance estimates, when the loop
//!               comes back from SAFE), then the command guard: finite (else zero and SAFE) and
//!               within the actuator limits (else clamped). After `stale_after_ticks` ticks
//!               without a fresh state, the graded fail-safe instead (`failsafe`): the law on
//!               its prediction (DEGRADED), then the ramp to the safe command (SAFE)
//!     publish:  command k (zero-copy) and notify the plant
//!     record:   the tick's timing into the pre-allocated histograms, then telemetry; a mode
//!               transition (NORMAL, DEGRADED, SAFE) is counted here and posted to the thread
//!               that logs it (one line a second per kind at most, with counts);
//!               then the control service is polled without blocking (`auvms ctl`: status,
//!               a law switch taken bumpless at the next fresh state, a live setting)
//!     next:     late? count the missed deadlines and skip to the next future one
//! ```
//!
//! The loop is generic over its [`Clock`] and its ports ([`ControllerIo`]): the daemon runs it
//! on `CLOCK_MONOTONIC` and iceoryx2, its unit tests on the mock clock and a scripted plant.
//! It allocates nothing, logs nothing and writes no file once a run has started.
//!
//! On SIGTERM the loop publishes a SAFE command before it returns.
//!
//! A run starts with the first state of a new run id and ends at the state flagged RUN_END,
//! when the plant has been silent for `plant_silent_ms`, when a state of another run arrives
//! (which starts the next run at once), or on SIGTERM. The timing files are written as the run
//! goes by a normal-priority thread (`crate::timing`); between runs, and only there, the run's
//! final files are written and the loop logs.

use auvms_config::ConfigFile;
use auvms_control::config::ControllerKind;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;

use auvms_ipc::{EventWait, IpcError};
use auvms_runtime::clock::{Clock, MonotonicClock, TickSchedule};
use auvms_runtime::rt_setup::{self, RtSetupError};
use auvms_runtime::LoopMode;
use ipc_types::{CommandMode, PlantState, ServiceNames, StateFlags, TickTiming, CHANNELS};

use super::boundary::{CommandCheck, StateChecks, StateRejection};
use super::control::{self, Change, Standing};
use super::events::{EventLog, LoopEvent, SafeCause};
use super::external::{ExternalSetpoint, Offer};
use super::io::ControllerIo;
use super::peer::{ExpectedPlant, PeerMismatch};
use super::tick::{self, CheckedState, ControllerTick};
use crate::config::{DaemonConfig, ReferenceSource};
use crate::timing::summary::{EndedRun, RunEnd, RunReport};
use crate::timing::{Metric, RunCounters, RunFiles, RunTiming};
use auvms_ipc::ControllerPorts;
use auvms_runtime::notify;

/// Why the daemon could not serve.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error(transparent)]
    Config(#[from] auvms_config::ConfigError),
    #[error("real-time set-up (--require-rt): {0}")]
    Rt(#[from] RtSetupError),
    #[error(transparent)]
    Ipc(#[from] IpcError),
    #[error("cannot start a helper thread (timing writer, event log): {0}")]
    Thread(std::io::Error),
    #[error("refusing run {run_id} of the plant on {prefix}: {mismatch}")]
    Peer {
        run_id: u64,
        prefix: String,
        /// Boxed: the error path only, and small `Result`s elsewhere.
        mismatch: Box<PeerMismatch>,
    },
}

/// A hook called after every tick, outside the deadline-critical part (tests count
/// allocations with it; it must not allocate or block in production use).
pub trait TickObserver {
    fn on_tick(&mut self, _run_id: u64, _tick: u64) {}
}

impl TickObserver for () {}

/// Options that are not part of the config file.
#[derive(Debug, Clone, Default)]
pub struct ServeOptions {
    /// Fail when a real-time set-up step is not possible.
    pub require_rt: bool,
    /// Return after this many runs (tests); serve forever when `None`.
    pub max_runs: Option<u64>,
    /// Test hook: once the loop has advanced this many times (ticks, and idle waits between
    /// runs), it stops advancing (sleeps until stopped), so the watchdog pings stop.
    pub stall_after_ticks: Option<u64>,
}

/// Serves runs until `stop` is set (or `options.max_runs` runs are done). Calls `on_run` after
/// each run, with its files written.
pub fn serve(
    config: &DaemonConfig,
    options: &ServeOptions,
    stop: &AtomicBool,
    observer: &mut impl TickObserver,
    on_run: impl FnMut(&RunReport),
) -> Result<(), ServeError> {
    // --- set-up: everything that allocates or can fail ---
    let (tick, scenario) = controller_tick(config)?;
    let names = ServiceNames::new(&config.service_prefix).map_err(IpcError::from)?;
    let rt = rt_setup::apply_to_current_thread(&config.rt_for_mode(), options.require_rt)?;
    tracing::info!("real-time set-up: {}", rt.summary());
    // iceoryx2's per-loan boxes are recycled on this thread (when the binary installs
    // `RecyclingAllocator`), so the steady-state loop does not touch the heap.
    auvms_runtime::alloc::recycle_on_this_thread();
    let external = external_setpoint(config);
    let ports = if external.is_some() {
        ControllerPorts::open_with_reference(&names, "auvms-controller")?
    } else {
        ControllerPorts::open(&names, "auvms-controller")?
    };
    let clock = MonotonicClock::new();
    tracing::info!(
        "serving {} mode on {} ({} at {} Hz, scenario {})",
        config.mode,
        names.prefix(),
        tick.law().controller().kind(),
        config.rate_hz,
        scenario.name
    );

    // --- systemd: ready once RT and the ports are up; the watchdog follows the loop ---
    let progress = Arc::new(AtomicU64::new(0));
    let _watchdog = notify::announce_ready(&progress);
    let events = EventLog::start().map_err(ServeError::Thread)?;

    let mut settings = LoopSettings::of(config);
    settings.expected = Some(ExpectedPlant::of(config, &scenario)?);
    let mut loop_state = Loop {
        settings,
        io: &ports,
        clock: &clock,
        stop,
        tick,
        progress: &progress,
        stall_after_ticks: options.stall_after_ticks,
        first_rejection: None,
        latest_rejection: None,
        events: &events,
        law_in_effect: config.controller.kind,
        gains: format!("gains: {}", config.gains_source()),
        external,
    };
    loop_state.serve_runs(config, options.max_runs, observer, on_run)?;
    drop(rt);
    Ok(())
}

/// The tracker of the external reference, when the config's reference source is one.
fn external_setpoint(config: &DaemonConfig) -> Option<ExternalSetpoint> {
    (config.reference_source == ReferenceSource::External)
        .then(|| ExternalSetpoint::new(&config.external_reference, config.period_ns()))
}

/// The config's scenario and the tick (state checks, law, command guard) that runs on it.
fn controller_tick(
    config: &DaemonConfig,
) -> Result<(ControllerTick, auvms_scenario::Scenario), ServeError> {
    config.validate()?;
    let scenario = auvms_scenario::load_scenario(&config.scenario)?;
    let checks = StateChecks {
        bounds: config.state_bounds.clone(),
        period_ns: config.period_ns(),
    };
    let tick = ControllerTick::new(
        &config.controller,
        &scenario,
        checks,
        config.failsafe_settings(),
        config.failsafe.safe_command,
    )?;
    Ok((tick, scenario))
}

/// Between runs: the ended run's final files and `summary.json`, written by a thread of its
/// own (off the loop thread, because the next run may already be waiting: a new plant
/// publishing while this one was SAFE), which hands back the run's report.
fn write_run_files(
    ended: EndedRun,
    timing: RunTiming,
) -> Result<std::thread::JoinHandle<RunReport>, ServeError> {
    std::thread::Builder::new()
        .name("run-files".into())
        .spawn(move || {
            auvms_runtime::rt_setup::demote_current_thread();
            ended.write_files(timing)
        })
        .map_err(ServeError::Thread)
}

/// Waits for a run's files to be written and hands its report to `on_run`.
fn report_run(writer: std::thread::JoinHandle<RunReport>, on_run: &mut impl FnMut(&RunReport)) {
    match writer.join() {
        Ok(run) => on_run(&run),
        Err(_) => tracing::error!("the thread writing a run's files panicked"),
    }
}

/// A state as the loop sees it.
enum Incoming {
    /// Newer than the last one used, of this run, its values checked.
    Fresh(CheckedState),
    /// Of another run, its values checked.
    OtherRun(CheckedState),
    /// Nothing new before the wait limit.
    Nothing,
}

/// The phase of the plant's tick grid, estimated from its publish times.
///
/// The plant publishes state k shortly after its tick `t_0 + k T` (its wake-up and one step
/// later), so `publish_time - k T` over-estimates `t_0` by that delay; the smallest value seen
/// over the first ticks is the best estimate. Only the first [`PhaseEstimate::ALIGN_TICKS`]
/// states refine it, so the schedule settles and then stays put.
struct PhaseEstimate {
    first_seq: u64,
    origin_ns: u64,
    period_ns: u64,
}

impl PhaseEstimate {
    const ALIGN_TICKS: u64 = 100;

    fn new(first: &PlantState, period_ns: u64) -> Self {
        Self {
            first_seq: first.header.seq,
            origin_ns: first.header.publish_time_ns,
            period_ns,
        }
    }

    /// Refines the estimate with `state`; true when it moved.
    fn refine(&mut self, state: &PlantState) -> bool {
        let k = state.header.seq.saturating_sub(self.first_seq);
        if k == 0 || k > Self::ALIGN_TICKS {
            return false;
        }
        let candidate = state
            .header
            .publish_time_ns
            .saturating_sub(k * self.period_ns);
        if candidate < self.origin_ns {
            self.origin_ns = candidate;
            true
        } else {
            false
        }
    }

    /// The controller's tick 0 (the plant's next tick after the first state), `lead_ns` early.
    fn schedule_origin_ns(&self, lead_ns: u64) -> u64 {
        (self.origin_ns + self.period_ns).saturating_sub(lead_ns)
    }
}

/// The loop's settings, in the units it uses (ns), read once from the config.
#[derive(Debug, Clone, Copy)]
struct LoopSettings {
    mode: LoopMode,
    period_ns: u64,
    /// How far before the plant's tick the deadline lies (`phase_lead_us`).
    lead_ns: u64,
    /// How long past the plant's tick a realtime tick waits for the state (`state_wait_us`).
    state_wait_ns: u64,
    /// No fresh state for this long ends the run (`plant_silent_ms`).
    silent_ns: u64,
    /// Ticks without a fresh state before SAFE (`stale_after_ticks`), to name in the log.
    stale_after_ticks: u32,
    /// How long a wait polls for the state before it blocks on the event (`[wait]`
    /// `state_spin_us` in realtime, `lockstep_spin_us` in lockstep); 0 never spins.
    spin_ns: u64,
    /// What a run's first state must announce; `None` takes any plant (the loop's own tests,
    /// whose scripted states announce nothing).
    expected: Option<ExpectedPlant>,
}

impl LoopSettings {
    fn of(config: &DaemonConfig) -> Self {
        let t = &config.thresholds;
        Self {
            mode: config.mode,
            period_ns: config.period_ns(),
            lead_ns: t.phase_lead_us * 1_000,
            state_wait_ns: t.state_wait_us * 1_000,
            silent_ns: t.plant_silent_ms * 1_000_000,
            stale_after_ticks: t.stale_after_ticks,
            spin_ns: match config.mode {
                LoopMode::Realtime => config.wait.state_spin_us * 1_000,
                LoopMode::Lockstep => config.wait.lockstep_spin_us * 1_000,
            },
            expected: None,
        }
    }
}

/// Polls per microsecond of spin at most: the bound of a spin whose clock does not move (the
/// mock clock). A poll (a receive and a clock read) takes far longer than 10 ns.
const SPIN_POLLS_PER_US: u64 = 100;

/// Where a run stands between two ticks.
struct RunProgress {
    run_id: u64,
    /// The controller's tick index within the run (the `seq` of its commands and telemetry).
    tick: u64,
    phase: PhaseEstimate,
    schedule: TickSchedule,
    /// The run's first state, answered by tick 0 without waiting.
    in_hand: Option<CheckedState>,
    /// Sequence number of the last fresh state.
    last_seq: u64,
    /// When the last fresh state was received.
    last_fresh_ns: u64,
    previous_wake_ns: Option<u64>,
}

/// When this tick's stages happened.
#[derive(Debug, Clone, Copy)]
struct TickTimes {
    /// The tick slept to a deadline of the schedule (realtime, after the run's first tick).
    scheduled: bool,
    deadline_ns: u64,
    wake_ns: u64,
    /// The state in hand (or the wait given up).
    state_ns: u64,
    /// The command published (or not).
    published_ns: u64,
}

/// What the step did.
#[derive(Debug, Clone, Copy)]
struct Stepped {
    /// The fresh state it answered.
    fresh: Option<PlantState>,
    /// A command goes out: an answer to the fresh state, or SAFE.
    publish: bool,
    /// The fail-safe's mode before this tick.
    was: CommandMode,
}

struct Loop<'a, C: Clock, Io: ControllerIo> {
    settings: LoopSettings,
    io: &'a Io,
    clock: &'a C,
    stop: &'a AtomicBool,
    /// Checks, law, guard and the count towards SAFE: the tick the in-process runner runs too.
    tick: ControllerTick,
    /// Bumped every time the loop advances; the watchdog thread pings only while it moves.
    progress: &'a AtomicU64,
    stall_after_ticks: Option<u64>,
    /// The first refusal of a run, logged between runs.
    first_rejection: Option<StateRejection>,
    /// The latest refusal since the last fresh state, named when the loop goes SAFE.
    latest_rejection: Option<StateRejection>,
    /// Where the loop's transitions go to be logged by another thread.
    events: &'a EventLog,
    /// The law of the last tick, to log a switch when it takes effect.
    law_in_effect: ControllerKind,
    /// `gains: <source>`, what a status request is told (built once, at start-up).
    gains: String,
    /// The external reference the law tracks (`reference_source = "external"`).
    external: Option<ExternalSetpoint>,
}

impl<C: Clock, Io: ControllerIo> Loop<'_, C, Io> {
    /// Run after run until stopped or `max_runs` are done; each ended run's files are written
    /// while the next one goes, and `on_run` gets its report once they are.
    fn serve_runs(
        &mut self,
        config: &DaemonConfig,
        max_runs: Option<u64>,
        observer: &mut impl TickObserver,
        mut on_run: impl FnMut(&RunReport),
    ) -> Result<(), ServeError> {
        let interval_ns = (config.timing.interval_s * 1e9).round() as u64;
        let mut pending: Option<CheckedState> = None;
        let mut writer: Option<std::thread::JoinHandle<RunReport>> = None;
        let mut last_run_id = 0;
        let mut runs = 0;
        while !self.stopped() && max_runs.is_none_or(|max| runs < max) {
            let files = RunFiles {
                output_dir: config.output_dir.clone(),
                mode: config.mode,
            };
            let mut timing = RunTiming::new(interval_ns, files).map_err(ServeError::Thread)?;
            let first = match pending.take() {
                Some(state) => {
                    self.check_peer(state.state(), &config.service_prefix)?;
                    state
                }
                None => match self.wait_for_new_run(last_run_id, &config.service_prefix)? {
                    Some(state) => state,
                    None => break,
                },
            };
            let run_id = first.state().header.run_id;
            let announced = first.state().announced;
            tracing::info!(
                "run {run_id} started: the plant serves scenario {:?} (digest {:#018x}), model digest {:#018x}",
                announced.scenario_name(),
                announced.scenario_digest,
                announced.model_digest
            );
            let cpu_at_start = auvms_runtime::host::CpuTimes::now();
            let (end, next) = self.run(first, &mut timing, observer);
            // A stall the run ended in is an episode too.
            let stalled = self.tick.failsafe().stale_in_a_row();
            if stalled > 0 {
                timing
                    .counters_mut()
                    .stall_episodes
                    .count(stalled, self.settings.period_ns);
            }
            pending = next;
            last_run_id = run_id;
            runs += 1;

            let ended = EndedRun {
                run_id,
                mode: config.mode,
                end,
                end_ns: self.clock.now_ns(),
                first_rejection: self.first_rejection.take().map(|e| e.to_string()),
                output_dir: config.output_dir.clone(),
                cpu_at_start,
                period_ns: self.settings.period_ns,
            };
            if let Some(previous) = writer.take() {
                report_run(previous, &mut on_run);
            }
            writer = Some(write_run_files(ended, timing)?);
        }
        if let Some(last) = writer.take() {
            report_run(last, &mut on_run);
        }
        Ok(())
    }

    fn stopped(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    /// The loop made progress: the watchdog may ping. With the stall test hook set, the loop
    /// stops here for good once it has advanced that often (until stopped).
    fn advanced(&self) {
        let count = self.progress.fetch_add(1, Ordering::Relaxed) + 1;
        if self.stall_after_ticks.is_some_and(|n| count >= n) {
            while !self.stopped() {
                std::thread::sleep(std::time::Duration::from_millis(10));
            }
        }
    }

    fn refused(&mut self, rejection: StateRejection, counters: &mut RunCounters) {
        counters.rejected_states += 1;
        self.first_rejection.get_or_insert(rejection);
        self.latest_rejection = Some(rejection);
    }

    /// A plant announcing another scenario, mode or period than this controller's is refused
    /// before the run's first command.
    fn check_peer(&self, state: &PlantState, prefix: &str) -> Result<(), ServeError> {
        match &self.settings.expected {
            Some(expected) => expected.check(state).map_err(|mismatch| ServeError::Peer {
                run_id: state.header.run_id,
                prefix: prefix.to_owned(),
                mismatch: Box::new(mismatch),
            }),
            None => Ok(()),
        }
    }

    /// Idle until a plant starts a run other than `last_run_id` (`None`: stopped first), or
    /// refuse the plant that does when it is not the one this controller is set up for. Not
    /// on the hot path.
    fn wait_for_new_run(
        &mut self,
        last_run_id: u64,
        prefix: &str,
    ) -> Result<Option<CheckedState>, ServeError> {
        const IDLE_WAIT_NS: u64 = 100_000_000;
        let silent_ns = self.settings.silent_ns;
        let mut rejected = 0_u64;
        while !self.stopped() {
            self.advanced();
            if let Some(state) = self.io.latest_state() {
                let age = self
                    .clock
                    .now_ns()
                    .saturating_sub(state.header.publish_time_ns);
                let new_run = state.header.run_id != 0 && state.header.run_id != last_run_id;
                let ended = StateFlags(state.flags).contains(StateFlags::RUN_END);
                // The history sample of a run that ended before this daemon looked is not a
                // run start.
                let run_start = new_run && !ended && age < silent_ns;
                let checked = state
                    .header
                    .check::<PlantState>()
                    .map_err(StateRejection::from);
                // The announcement is read only from a peer of this protocol and layout.
                if checked.is_ok() && run_start {
                    self.check_peer(&state, prefix)?;
                }
                match checked.and_then(|()| CheckedState::check(&state, self.tick.checks())) {
                    Err(e) => {
                        rejected += 1;
                        if rejected == 1 {
                            tracing::error!("refusing states on the state service: {e}");
                        }
                    }
                    Ok(checked) if run_start => return Ok(Some(checked)),
                    Ok(_) => {}
                }
            }
            self.serve_control(None, 0, &RunCounters::default());
            let deadline = self.clock.now_ns() + IDLE_WAIT_NS;
            if self.io.wait_for_state_until(self.clock, deadline) == EventWait::Notified {
                self.io.drain_state_events();
            }
        }
        Ok(None)
    }

    /// One run, from its first state. Returns how it ended and, when a state of another run
    /// ended it, that state.
    fn run(
        &mut self,
        first: CheckedState,
        timing: &mut RunTiming,
        observer: &mut impl TickObserver,
    ) -> (RunEnd, Option<CheckedState>) {
        let s = self.settings;
        let first_q = first.state().q;
        let phase = PhaseEstimate::new(first.state(), s.period_ns);
        let mut run = RunProgress {
            run_id: first.state().header.run_id,
            tick: 0,
            schedule: TickSchedule::new(phase.schedule_origin_ns(s.lead_ns), s.period_ns),
            phase,
            in_hand: Some(first),
            last_seq: 0,
            last_fresh_ns: self.clock.now_ns(),
            previous_wake_ns: None,
        };
        self.tick.start_run();
        if let Some(external) = &mut self.external {
            external.start_run(&first_q);
        }
        timing.start(run.run_id, self.clock.now_ns());

        loop {
            // --- wake ---
            // The run's first tick answers the state in hand at once; realtime ticks after it
            // sleep to their absolute deadline.
            let scheduled = s.mode == LoopMode::Realtime && run.tick > 0;
            let deadline_ns = run.schedule.next_deadline_ns();
            let wake_ns = if scheduled {
                self.clock.sleep_until_ns(deadline_ns)
            } else {
                self.clock.now_ns()
            };
            if self.stopped() {
                self.publish_safe_before_stopping(&run);
                return (RunEnd::Stopped, None);
            }

            let incoming = self.receive(&mut run, scheduled, deadline_ns, wake_ns, timing);
            let state_ns = self.clock.now_ns();
            self.track_external_reference(&run, state_ns, timing.counters_mut());
            let stepped = match incoming {
                Incoming::OtherRun(state) => return (RunEnd::NewRun, Some(state)),
                Incoming::Fresh(state) => self.step(Some(&state), &mut run, state_ns, timing),
                Incoming::Nothing => self.step(None, &mut run, state_ns, timing),
            };
            if stepped.publish {
                self.publish(&run);
            }
            let times = TickTimes {
                scheduled,
                deadline_ns,
                wake_ns,
                state_ns,
                published_ns: self.clock.now_ns(),
            };
            self.record(&mut run, &stepped, &times, timing);
            observer.on_tick(run.run_id, run.tick);
            self.advanced();

            // --- end of run? ---
            if stepped
                .fresh
                .is_some_and(|state| StateFlags(state.flags).contains(StateFlags::RUN_END))
            {
                return (RunEnd::Completed, None);
            }
            let now = self.clock.now_ns();
            if now.saturating_sub(run.last_fresh_ns) > s.silent_ns {
                return (RunEnd::PlantSilent, None);
            }

            // --- next deadline: skip the missed ones, no burst ---
            if scheduled {
                timing.counters_mut().missed_deadlines += run.schedule.advance(now);
            } else if s.mode == LoopMode::Realtime {
                // The run's first tick was not on the schedule: start at the first future
                // deadline of the plant's grid.
                run.schedule = TickSchedule::starting_after(
                    run.phase.schedule_origin_ns(s.lead_ns),
                    s.period_ns,
                    now,
                );
            }
            timing.maybe_rotate(now);
            run.tick += 1;
        }
    }

    /// Receive: the state in hand, or the newest usable state, waiting for it until the tick
    /// gives up: `state_wait_us` past the plant's tick (realtime), at once (the run's first
    /// realtime tick), or `plant_silent_ms` (lockstep).
    fn receive(
        &mut self,
        run: &mut RunProgress,
        scheduled: bool,
        deadline_ns: u64,
        wake_ns: u64,
        timing: &mut RunTiming,
    ) -> Incoming {
        if let Some(state) = run.in_hand.take() {
            return Incoming::Fresh(state);
        }
        let s = self.settings;
        let give_up_ns = match s.mode {
            LoopMode::Realtime if scheduled => deadline_ns + s.lead_ns + s.state_wait_ns,
            LoopMode::Realtime => wake_ns,
            LoopMode::Lockstep => wake_ns + s.silent_ns,
        };
        // realtime: a state published more than half a period before this tick's plant tick
        // belongs to an earlier tick (this loop was late for it); answering it now would lock
        // the loop one tick behind the plant, so wait for this tick's state instead.
        let not_before_ns =
            scheduled.then(|| (deadline_ns + s.lead_ns).saturating_sub(s.period_ns / 2));
        let wanted = Wanted {
            run_id: run.run_id,
            after_seq: run.last_seq,
            not_before_ns,
            // A plant that went away may be replaced at any time; while the run is live only a
            // plant just starting (a new run id at a low sequence number) ends it.
            other_run_from_seq: if self.tick.current().is_safe() {
                u64::MAX
            } else {
                u64::from(s.stale_after_ticks)
            },
        };
        // Spin for the state first, bounded: realtime only on the schedule (the run's first
        // tick does not wait), from the wake-up, which lies just before the state is due.
        let spin_until_ns = match s.mode {
            LoopMode::Realtime if !scheduled => wake_ns,
            _ => (wake_ns + s.spin_ns).min(give_up_ns),
        };
        self.wait_for_state(wanted, spin_until_ns, give_up_ns, timing.counters_mut())
    }

    /// Polls for a usable state until the clock reaches `until_ns`, and for at most
    /// [`SPIN_POLLS_PER_US`] polls per microsecond of the spin (so a clock that does not move
    /// ends it too). Lockstep yields the CPU between polls: a peer on the same core, or a
    /// recorder, may need it, and there is no deadline to keep; realtime spins on the CPU.
    /// Refusals are counted.
    fn spin_for_state(
        &mut self,
        wanted: &Wanted,
        until_ns: u64,
        counters: &mut RunCounters,
    ) -> Option<Incoming> {
        let max_polls = self.settings.spin_ns / 1_000 * SPIN_POLLS_PER_US;
        let yielding = self.settings.mode == LoopMode::Lockstep;
        for _ in 0..max_polls {
            if let Some(incoming) = self.take(wanted, counters) {
                return Some(incoming);
            }
            if self.clock.now_ns() >= until_ns || self.stopped() {
                return None;
            }
            if yielding {
                std::thread::yield_now();
            } else {
                std::hint::spin_loop();
            }
        }
        None
    }

    /// The newest state waiting, if it is one this tick can use; refusals are counted.
    fn take(&mut self, wanted: &Wanted, counters: &mut RunCounters) -> Option<Incoming> {
        let state = self.io.latest_state()?;
        match classify(&state, wanted, self.tick.checks()) {
            Ok(incoming) => incoming,
            Err(rejection) => {
                self.refused(rejection, counters);
                None
            }
        }
    }

    /// The newest usable state: polled for until `spin_until_ns` (bounded, see
    /// [`Self::spin_for_state`]), then waited for on the state event until `give_up_ns`.
    ///
    /// Read first, consume the notifications second: woken by the plant's notification, the
    /// loop answers the state without first spending the syscalls that consume it (they come
    /// at the next tick's first look, before the state is due). Nothing is lost by it: before
    /// every wait the notifications are consumed and the state service read once more, so a
    /// state landing between a read and the drain is found by that read.
    fn wait_for_state(
        &mut self,
        wanted: Wanted,
        spin_until_ns: u64,
        give_up_ns: u64,
        counters: &mut RunCounters,
    ) -> Incoming {
        let mut spin = self.settings.spin_ns > 0 && spin_until_ns > self.clock.now_ns();
        loop {
            if let Some(incoming) = self.take(&wanted, counters) {
                return incoming;
            }
            self.io.drain_state_events();
            if let Some(incoming) = self.take(&wanted, counters) {
                return incoming;
            }
            if self.stopped() {
                return Incoming::Nothing;
            }
            if std::mem::take(&mut spin) {
                if let Some(incoming) = self.spin_for_state(&wanted, spin_until_ns, counters) {
                    return incoming;
                }
            }
            let woke = self.io.wait_for_state_until(self.clock, give_up_ns);
            if woke == EventWait::DeadlineReached {
                // One last look: the state may have landed with the deadline.
                return self.take(&wanted, counters).unwrap_or(Incoming::Nothing);
            }
        }
    }

    /// The newest external reference offered to its tracker, and the setpoint one tick on
    /// handed to the law; a refusal, a late message or the reference going stale is posted
    /// to the event log. Nothing without an external reference source.
    fn track_external_reference(
        &mut self,
        run: &RunProgress,
        now_ns: u64,
        counters: &mut RunCounters,
    ) {
        let Some(external) = &mut self.external else {
            return;
        };
        let (run_id, tick) = (run.run_id, run.tick);
        let counters = &mut counters.external_reference;
        if let Some(message) = self.io.latest_reference() {
            match external.offer(&message, now_ns, counters) {
                Offer::Accepted => {}
                Offer::Rejected(why) => {
                    self.events
                        .post(LoopEvent::ReferenceRefused { run_id, tick, why });
                }
                Offer::Late { age_ns } => self.events.post(LoopEvent::ReferenceLate {
                    run_id,
                    tick,
                    age_ms: age_ns / 1_000_000,
                }),
            }
        }
        let (reference, went_stale) = external.advance(now_ns, counters);
        if went_stale {
            self.events.post(LoopEvent::ReferenceStale {
                run_id,
                tick,
                after_ms: external.stale_after_ms(),
            });
        }
        self.tick.set_given_reference(reference);
    }

    /// Step: the tick on the fresh state (law and command guard), or, without one, a tick
    /// towards SAFE.
    fn step(
        &mut self,
        fresh: Option<&CheckedState>,
        run: &mut RunProgress,
        state_ns: u64,
        timing: &mut RunTiming,
    ) -> Stepped {
        let was = self.tick.current().mode;
        let stale_before = self.tick.failsafe().stale_in_a_row();
        let counters = timing.counters_mut();
        let answered = match fresh {
            Some(checked) => match self.tick.step(checked) {
                Ok(_) => {
                    self.latest_rejection = None;
                    run.last_seq = checked.state().header.seq;
                    run.last_fresh_ns = state_ns;
                    Some(*checked.state())
                }
                Err(_) => {
                    counters.rejected_states += 1;
                    None
                }
            },
            None => None,
        };
        let mut publish = answered.is_some();
        if answered.is_some() {
            if stale_before > 0 {
                counters
                    .stall_episodes
                    .count(stale_before, self.settings.period_ns);
            }
        } else {
            counters.stale_ticks += 1;
            // DEGRADED, then SAFE, until fresh states come back; then pick up again.
            if let Some(out) = self.tick.without_state(state_ns) {
                match out.mode {
                    CommandMode::Degraded => counters.degraded_ticks += 1,
                    _ => counters.safe_ticks += 1,
                }
                publish = true;
            }
        }
        Stepped {
            fresh: answered,
            publish,
            was,
        }
    }

    /// Publish: command k (zero-copy), and the plant is woken.
    fn publish(&self, run: &RunProgress) {
        let out = self.tick.current();
        let now = self.clock.now_ns();
        self.io
            .publish_command(&tick::command(run.run_id, run.tick, now, out));
    }

    /// On SIGTERM: a zero SAFE command, so the plant does not hold the last force.
    fn publish_safe_before_stopping(&self, run: &RunProgress) {
        let mut out = *self.tick.current();
        out.law.output.u = [0.0; CHANNELS];
        out.mode = CommandMode::Safe;
        let now = self.clock.now_ns();
        self.io
            .publish_command(&tick::command(run.run_id, run.tick, now, &out));
    }

    /// Record, after the deadline-critical part: counters, the SAFE transition, the tick's
    /// timing into the pre-allocated histograms, the phase estimate, then telemetry.
    fn record(
        &mut self,
        run: &mut RunProgress,
        stepped: &Stepped,
        times: &TickTimes,
        timing: &mut RunTiming,
    ) {
        let s = self.settings;
        let out = *self.tick.current();
        match out.check {
            CommandCheck::Passed => {}
            CommandCheck::Clamped => timing.counters_mut().clamped_commands += 1,
            CommandCheck::NonFinite => timing.counters_mut().non_finite_commands += 1,
        }
        if out.mode != stepped.was {
            self.note_transition(run, stepped.was, out.mode, out.check, timing.counters_mut());
        }
        timing.counters_mut().ticks += 1;
        let mut tick_timing = TickTiming {
            missed_deadlines: timing.counters().missed_deadlines,
            stale_ticks: timing.counters().stale_ticks,
            ..TickTiming::default()
        };
        if times.scheduled {
            let latency = times.wake_ns.saturating_sub(times.deadline_ns);
            timing.record(Metric::WakeLatency, latency);
            tick_timing.wake_latency_ns = times.wake_ns as i64 - times.deadline_ns as i64;
            if let Some(previous) = run.previous_wake_ns {
                timing.record(Metric::LoopPeriod, times.wake_ns - previous);
            }
            run.previous_wake_ns = Some(times.wake_ns);
        }
        if let Some(state) = &stepped.fresh {
            let compute = times.published_ns - times.state_ns;
            let age = times.state_ns.saturating_sub(state.header.publish_time_ns);
            timing.record(Metric::Compute, compute);
            tick_timing.compute_ns = compute;
            // The first state was received while no run was live; its age includes the
            // run's set-up (its histograms, the start-up log line), not the loop's wait.
            if run.tick > 0 {
                timing.record(Metric::StateAge, age);
                tick_timing.state_age_ns = age;
            }
            if state.last_round_trip_ns != 0 {
                timing.record(Metric::RoundTrip, state.last_round_trip_ns);
                tick_timing.round_trip_ns = state.last_round_trip_ns;
            }
            if state.last_command_age_ns != u64::MAX {
                timing.record(Metric::CommandAge, state.last_command_age_ns);
            }
            if s.mode == LoopMode::Realtime && run.phase.refine(state) {
                run.schedule
                    .realign(run.phase.schedule_origin_ns(s.lead_ns));
            }
        }
        let now = self.clock.now_ns();
        self.io.publish_telemetry(&tick::telemetry(
            run.run_id,
            run.tick,
            now,
            &out,
            &tick_timing,
        ));
        if out.kind != self.law_in_effect {
            self.events.post(LoopEvent::LawSwitched {
                run_id: run.run_id,
                tick: run.tick,
                from: self.law_in_effect,
                to: out.kind,
            });
            self.law_in_effect = out.kind;
        }
        self.serve_control(Some(run.run_id), run.tick, timing.counters());
    }

    /// Answers the control requests waiting, without blocking; a switch or a setting takes
    /// effect in the tick, and is posted to the event log.
    fn serve_control(&mut self, run_id: Option<u64>, tick: u64, counters: &RunCounters) {
        let standing = Standing {
            run_id,
            tick,
            counters,
            gains: &self.gains,
        };
        let io = self.io;
        let (controller, settings, events) = (&mut self.tick, &mut self.settings, self.events);
        io.serve_control(|request| {
            let (response, change) = control::answer(request, controller, &standing);
            if let Change::StaleAfterTicks(ticks) = change {
                settings.stale_after_ticks = ticks;
            }
            if let Some(event) = change.event(&standing) {
                events.post(event);
            }
            response
        });
    }

    /// Counts a transition of the fail-safe and posts it to the logging thread; called after
    /// the command is published, never before.
    fn note_transition(
        &mut self,
        run: &RunProgress,
        from: CommandMode,
        to: CommandMode,
        check: CommandCheck,
        counters: &mut RunCounters,
    ) {
        let (run_id, tick) = (run.run_id, run.tick);
        let cause = || {
            if check == CommandCheck::NonFinite {
                SafeCause::NonFiniteCommand
            } else {
                match self.latest_rejection {
                    Some(rejection) => SafeCause::Refused(rejection),
                    None => SafeCause::NoFreshState {
                        ticks: self.settings.stale_after_ticks,
                    },
                }
            }
        };
        let event = match to {
            CommandMode::Degraded => {
                counters.degraded_entries += 1;
                LoopEvent::DegradedEntered {
                    run_id,
                    tick,
                    cause: cause(),
                }
            }
            CommandMode::Safe => {
                counters.safe_entries += 1;
                let event = LoopEvent::SafeEntered {
                    run_id,
                    tick,
                    cause: cause(),
                };
                self.latest_rejection = None;
                event
            }
            CommandMode::Normal => LoopEvent::Recovered { run_id, tick, from },
        };
        self.events.post(event);
    }
}

/// Which state a tick waits for.
struct Wanted {
    run_id: u64,
    /// Only states after this sequence number are fresh.
    after_seq: u64,
    /// Only states published at or after this time are this tick's.
    not_before_ns: Option<u64>,
    /// A state of another run id starts that run only below this sequence number (a plant
    /// that is just starting); above it, it is refused as a mismatched run.
    other_run_from_seq: u64,
}

/// Sorts a received state: `Ok(Some)` usable, `Ok(None)` not the one this tick waits for,
/// `Err` refused.
fn classify(
    state: &PlantState,
    wanted: &Wanted,
    checks: &StateChecks,
) -> Result<Option<Incoming>, StateRejection> {
    state.header.check::<PlantState>()?;
    let h = &state.header;
    if h.run_id == 0 {
        return Err(StateRejection::NoRunId);
    }
    if h.run_id != wanted.run_id {
        if h.seq >= wanted.other_run_from_seq {
            return Err(StateRejection::OtherRun {
                serving: wanted.run_id,
                received: h.run_id,
            });
        }
        return Ok(Some(Incoming::OtherRun(CheckedState::check(
            state, checks,
        )?)));
    }
    if h.seq <= wanted.after_seq {
        // Each sample is delivered once, so an old sequence number is a plant going back.
        return Err(StateRejection::SeqBackwards {
            run_id: h.run_id,
            last: wanted.after_seq,
            received: h.seq,
        });
    }
    let last_of_run = StateFlags(state.flags).contains(StateFlags::RUN_END);
    if !last_of_run
        && wanted
            .not_before_ns
            .is_some_and(|t| state.header.publish_time_ns < t)
    {
        return Ok(None);
    }
    Ok(Some(Incoming::Fresh(CheckedState::check(state, checks)?)))
}

#[cfg(test)]
mod loop_tests;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rt::boundary::StateBounds;

    const RUN: u64 = 42;
    const OTHER_RUN: u64 = 43;
    const LAST_SEQ: u64 = 100;
    const STALE_AFTER: u64 = 3;
    const PERIOD_NS: u64 = 1_000_000;

    fn state(run_id: u64, seq: u64) -> PlantState {
        PlantState::at_rest(run_id, seq, PERIOD_NS, 1_000_000)
    }

    fn live_run() -> Wanted {
        Wanted {
            run_id: RUN,
            after_seq: LAST_SEQ,
            not_before_ns: None,
            other_run_from_seq: STALE_AFTER,
        }
    }

    fn sort(state: &PlantState, wanted: &Wanted) -> Result<&'static str, StateRejection> {
        let checks = StateChecks {
            bounds: StateBounds::default(),
            period_ns: PERIOD_NS,
        };
        classify(state, wanted, &checks).map(|incoming| match incoming {
            Some(Incoming::Fresh(_)) => "fresh",
            Some(Incoming::OtherRun(_)) => "other run",
            Some(Incoming::Nothing) | None => "not this tick's",
        })
    }

    #[test]
    fn the_next_state_of_the_run_is_fresh() {
        assert_eq!(sort(&state(RUN, LAST_SEQ + 1), &live_run()), Ok("fresh"));
    }

    #[test]
    fn a_sequence_number_going_backwards_is_refused() {
        assert!(matches!(
            sort(&state(RUN, LAST_SEQ - 5), &live_run()),
            Err(StateRejection::SeqBackwards { .. })
        ));
    }

    #[test]
    fn run_id_zero_is_refused() {
        assert_eq!(
            sort(&state(0, LAST_SEQ + 1), &live_run()),
            Err(StateRejection::NoRunId)
        );
    }

    #[test]
    fn another_run_mid_stream_is_refused_while_the_run_is_live() {
        assert!(matches!(
            sort(&state(OTHER_RUN, 500), &live_run()),
            Err(StateRejection::OtherRun { .. })
        ));
    }

    #[test]
    fn a_plant_just_starting_another_run_ends_the_live_one() {
        assert_eq!(sort(&state(OTHER_RUN, 0), &live_run()), Ok("other run"));
    }

    #[test]
    fn while_safe_any_other_run_is_taken() {
        let safe = Wanted {
            other_run_from_seq: u64::MAX,
            ..live_run()
        };
        assert_eq!(sort(&state(OTHER_RUN, 500), &safe), Ok("other run"));
    }

    #[test]
    fn a_new_run_with_a_nan_is_refused_before_it_starts() {
        let mut s = state(OTHER_RUN, 0);
        s.q[1] = f64::NAN;
        assert!(matches!(
            sort(&s, &live_run()),
            Err(StateRejection::NonFinite { .. })
        ));
    }

    #[test]
    fn a_new_run_on_another_period_is_refused_before_it_starts() {
        let mut s = state(OTHER_RUN, 2);
        s.sim_time_ns = 4 * PERIOD_NS;
        assert!(matches!(
            sort(&s, &live_run()),
            Err(StateRejection::OffPeriod { seq: 2, .. })
        ));
    }

    #[test]
    fn a_state_of_another_protocol_is_refused() {
        let mut s = state(RUN, LAST_SEQ + 1);
        s.header.protocol_version += 1;
        assert!(matches!(
            sort(&s, &live_run()),
            Err(StateRejection::Header(_))
        ));
    }
}
