//! The plant process loop: `auvms-plant serve`.
//!
//! Set-up (model, scenario, simulator, RT, ports on this thread), then one run:
//!
//! ```text
//! for k in 0..=N:
//!     realtime: wait for tick k's absolute deadline, taking commands as they arrive
//!               (each arrival is timestamped: the round trip of state k-1 ends there)
//!     lockstep: wait for the command answering state k-1
//!     k > 0:    step the simulator over one period with the command held (zero-order hold),
//!               or with zero force if the last command is older than command_timeout
//!     publish state k (flag RUN_END at k = N) and notify the controller
//! ```
//!
//! Injected faults ([`crate::inject`]) act at the start of a tick (freeze, crash) and on the
//! state published (NaN).
//!
//! The plant is the sensor clock: in realtime mode it never waits for the controller; the
//! controller phase-aligns to the plant's ticks. Nothing here allocates, logs or writes files
//! once the loop runs.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;

use ipc_types::{CommandMode, ControlCommand, HeaderError, ServiceNames, StateFlags, CHANNELS};

use crate::config::PlantConfig;
use crate::inject::{self, Fault, FaultPlan};
use crate::state::{state_message, StateStamp};
use auvms_ipc::{EventWait, IpcError, PlantPorts};
use auvms_runtime::clock::{Clock, MonotonicClock, TickSchedule};
use auvms_runtime::notify;
use auvms_runtime::rt_setup::{self, RtSetupError};
use auvms_runtime::LoopMode;
use plant_sim::{SimError, Simulator};

/// Why the plant could not run.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error(transparent)]
    Config(#[from] auvms_config::ConfigError),
    #[error("simulator: {0}")]
    Sim(#[from] SimError),
    #[error("real-time set-up (--require-rt): {0}")]
    Rt(#[from] RtSetupError),
    #[error(transparent)]
    Ipc(#[from] IpcError),
}

/// What happened in a run, for the log line at the end.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PlantRunSummary {
    pub run_id: u64,
    pub states_published: u64,
    /// realtime: ticks whose deadline had passed before the plant got to them.
    pub missed_ticks: u64,
    /// Steps taken with zero force because no command was fresh enough.
    pub command_timeouts: u64,
    pub commands_received: u64,
    /// Commands refused (other protocol or layout, other run, non-finite force, bad mode).
    pub rejected_commands: u64,
    pub first_rejection: Option<HeaderError>,
    pub publish_failures: u64,
    /// The run ended early on SIGTERM / SIGINT.
    pub interrupted: bool,
}

/// The last command accepted.
#[derive(Debug, Clone, Copy)]
struct HeldCommand {
    u: [f64; CHANNELS],
    publish_time_ns: u64,
    state_seq: u64,
    safe: bool,
}

/// Commands as they arrive, and the round trip of the last state published.
struct CommandInbox {
    run_id: u64,
    held: Option<HeldCommand>,
    /// Publish time and sequence number of the last state published.
    last_state_seq: u64,
    last_state_publish_ns: u64,
    /// Round trip of the last state, once its command arrived; 0 until then.
    last_round_trip_ns: u64,
}

impl CommandInbox {
    /// Takes the newest command waiting, if any, and timestamps its arrival.
    fn take(&mut self, ports: &PlantPorts, clock: &impl Clock, summary: &mut PlantRunSummary) {
        let Ok(Some(command)) = ports.latest_command() else {
            return;
        };
        let arrival_ns = clock.now_ns();
        summary.commands_received += 1;
        if let Err(e) = command.header.check::<ControlCommand>() {
            summary.rejected_commands += 1;
            summary.first_rejection.get_or_insert(e);
            return;
        }
        let mode = CommandMode::from_u32(command.mode);
        if command.header.run_id != self.run_id
            || mode.is_none()
            || command.u.iter().any(|u| !u.is_finite())
        {
            summary.rejected_commands += 1;
            return;
        }
        if command.state_seq == self.last_state_seq && self.last_round_trip_ns == 0 {
            self.last_round_trip_ns = arrival_ns.saturating_sub(self.last_state_publish_ns);
        }
        self.held = Some(HeldCommand {
            u: command.u,
            publish_time_ns: command.header.publish_time_ns,
            state_seq: command.state_seq,
            safe: mode == Some(CommandMode::Safe),
        });
    }

    /// The force to hold over the next period, its command's age, and whether it timed out.
    ///
    /// A command is held only while it stays within `timeout_ns` for the whole period it would
    /// be held: no force from a command older than the timeout is ever applied.
    fn force_to_apply(
        &self,
        now_ns: u64,
        period_ns: u64,
        timeout_ns: Option<u64>,
    ) -> ([f64; CHANNELS], u64, bool) {
        match self.held {
            None => ([0.0; CHANNELS], u64::MAX, true),
            Some(c) => {
                let age = now_ns.saturating_sub(c.publish_time_ns);
                if timeout_ns.is_some_and(|limit| age + period_ns > limit) {
                    ([0.0; CHANNELS], age, true)
                } else if c.safe {
                    ([0.0; CHANNELS], age, false)
                } else {
                    (c.u, age, false)
                }
            }
        }
    }
}

/// A run id that differs between starts: the monotonic clock mixed with the pid; never 0.
pub fn fresh_run_id() -> u64 {
    let t = auvms_runtime::clock::monotonic_now_ns();
    let mixed = (t ^ (u64::from(std::process::id()) << 40)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    mixed.max(1)
}

/// Runs one scenario against whatever controller answers on `config.service_prefix`.
pub fn serve(
    config: &PlantConfig,
    require_rt: bool,
    faults: &[Fault],
    stop: &AtomicBool,
) -> Result<PlantRunSummary, ServeError> {
    // --- set-up: everything that allocates or can fail happens here ---
    let model = config.model()?;
    let scenario = config.scenario()?;
    let mut sim = Simulator::new(&model, &scenario)?;
    let names = ServiceNames::new(&config.service_prefix).map_err(IpcError::from)?;
    let run_id = if config.run_id == 0 {
        fresh_run_id()
    } else {
        config.run_id
    };
    let rt = rt_setup::apply_to_current_thread(&config.rt, require_rt)?;
    tracing::info!("real-time set-up: {}", rt.summary());
    auvms_runtime::alloc::recycle_on_this_thread();
    let ports = PlantPorts::open(&names, "auvms-plant")?;
    let clock = MonotonicClock::new();
    let mut faults = FaultPlan::new(faults);
    if !faults.is_empty() {
        tracing::warn!("injecting faults: {faults:?}");
    }
    let progress = Arc::new(AtomicU64::new(0));
    let _watchdog = notify::announce_ready(&progress);

    let period_ns = (sim.period_s() * 1e9).round() as u64;
    let last_seq = (scenario.duration_s / sim.period_s()).round() as u64;
    let command_timeout_ns = (config.command_timeout_ms * 1e6).round() as u64;
    let lockstep_wait_ns = config.lockstep_wait_ms * 1_000_000;
    let mode_flag = match config.mode {
        LoopMode::Realtime => 0,
        LoopMode::Lockstep => StateFlags::LOCKSTEP,
    };
    tracing::info!(
        "run {run_id}: {} mode, scenario {}, {} states at {} ns on {}",
        config.mode,
        scenario.name,
        last_seq + 1,
        period_ns,
        names.prefix()
    );

    let mut summary = PlantRunSummary {
        run_id,
        ..PlantRunSummary::default()
    };
    let mut inbox = CommandInbox {
        run_id,
        held: None,
        last_state_seq: 0,
        last_state_publish_ns: 0,
        last_round_trip_ns: 0,
    };
    let mut schedule = TickSchedule::new(
        clock.now_ns() + config.start_delay_ms * 1_000_000,
        period_ns,
    );
    let mut last_command_age_ns = u64::MAX;

    // --- the loop ---
    for seq in 0..=last_seq {
        let mut timeout_flag = 0;
        match config.mode {
            LoopMode::Realtime => {
                // Sleep to the tick, waking for every command on the way. A command is read
                // (and its arrival timestamped) before its notification is consumed; see
                // `auvms_ipc::wait_for_notification_until` for why the second read is needed.
                let deadline = schedule.next_deadline_ns();
                let listener = ports.command_listener();
                loop {
                    inbox.take(&ports, &clock, &mut summary);
                    auvms_ipc::drain_events(listener);
                    inbox.take(&ports, &clock, &mut summary);
                    match auvms_ipc::wait_for_notification_until(listener, &clock, deadline) {
                        EventWait::DeadlineReached => break,
                        EventWait::Notified | EventWait::Interrupted => {}
                    }
                    if stop.load(Ordering::Relaxed) {
                        break;
                    }
                }
                inbox.take(&ports, &clock, &mut summary);
            }
            LoopMode::Lockstep if seq > 0 => {
                let give_up = clock.now_ns() + lockstep_wait_ns;
                let listener = ports.command_listener();
                let answered =
                    |inbox: &CommandInbox| inbox.held.is_some_and(|c| c.state_seq == seq - 1);
                loop {
                    inbox.take(&ports, &clock, &mut summary);
                    if answered(&inbox) || stop.load(Ordering::Relaxed) {
                        break;
                    }
                    auvms_ipc::drain_events(listener);
                    inbox.take(&ports, &clock, &mut summary);
                    if answered(&inbox) {
                        break;
                    }
                    if auvms_ipc::wait_for_notification_until(listener, &clock, give_up)
                        == EventWait::DeadlineReached
                    {
                        inbox.held = None;
                        break;
                    }
                }
            }
            LoopMode::Lockstep => {}
        }
        if stop.load(Ordering::Relaxed) {
            summary.interrupted = true;
            break;
        }
        progress.fetch_add(1, Ordering::Relaxed);
        let injected = faults.at(seq as f64 * sim.period_s());
        if injected.crash {
            inject::crash();
        }
        if injected.freeze_ns > 0 {
            clock.sleep_until_ns(clock.now_ns() + injected.freeze_ns);
        }

        if seq > 0 {
            // Lockstep applies the answer whatever its age (a slow controller must not change
            // the trajectory); realtime holds the last command for at most command_timeout.
            let timeout = (config.mode == LoopMode::Realtime).then_some(command_timeout_ns);
            let (u, age, timed_out) = inbox.force_to_apply(clock.now_ns(), period_ns, timeout);
            if timed_out {
                summary.command_timeouts += 1;
                timeout_flag = StateFlags::COMMAND_TIMEOUT;
            }
            last_command_age_ns = age;
            sim.step(&u);
        }

        let mut snapshot = sim.snapshot();
        let mut fault_flag = 0;
        if injected.corrupt_state {
            snapshot.q[0] = f64::NAN;
            fault_flag = StateFlags::FAULT_INJECTED;
        }
        let end_flag = if seq == last_seq {
            StateFlags::RUN_END
        } else {
            0
        };
        let mut stamp = StateStamp {
            run_id,
            seq,
            publish_time_ns: 0,
            last_round_trip_ns: inbox.last_round_trip_ns,
            last_command_age_ns,
            flags: mode_flag | timeout_flag | end_flag | fault_flag,
        };
        stamp.publish_time_ns = clock.now_ns();
        match ports.publish_state(&state_message(&snapshot, &stamp)) {
            Ok(()) => summary.states_published += 1,
            Err(_) => summary.publish_failures += 1,
        }
        inbox.last_state_seq = seq;
        inbox.last_state_publish_ns = stamp.publish_time_ns;
        inbox.last_round_trip_ns = 0;

        if config.mode == LoopMode::Realtime {
            summary.missed_ticks += schedule.advance(clock.now_ns());
        }
    }
    drop(rt);
    Ok(summary)
}
