//! The IPC baseline: a bare iceoryx2 ping-pong between two processes, with payloads of the
//! project's message sizes (a [`PlantState`]-sized ping, a [`ControlCommand`]-sized pong), so
//! the project's round trip can be compared with what iceoryx2 itself costs on this machine.
//!
//! Two variants, paced at the control rate like the real loop:
//! * **busy-poll**: both sides spin on `receive()`, at normal priority (a spinning SCHED_FIFO
//!   thread is throttled by the kernel); the floor of shared-memory latency;
//! * **event-driven**: both sides sleep in an event `Listener` and are woken by the peer's
//!   `Notifier`, at SCHED_FIFO; the mechanism the daemon uses, and its baseline.
//!
//! The peer is the running executable (`auvms`) started again with its hidden
//! `bench --ipc-peer` option, which serves [`crate::serve_ipc_peer`].

use std::process::{Child, Command, Stdio};
use std::time::Duration;

use auvms_ipc::pingpong::{PairNames, PairPorts};
use hdrhistogram::Histogram;
use iceoryx2::prelude::*;
use ipc_types::{ControlCommand, PlantState};

use super::figure::{latency_histogram, record};
use auvms_runtime::clock::{monotonic_now_ns as monotonic_ns, Clock, MonotonicClock, TickSchedule};
use auvms_runtime::rt_setup::{apply_to_current_thread, RtConfig};

use super::rt_shortfall;
use super::timer::PERIOD_NS;

const SEQ_BYTES: usize = 2 * size_of::<u64>();

/// Sent by the measuring side; as large as a [`PlantState`].
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("auvms::bench::Ping.v1")]
#[repr(C)]
pub struct Ping {
    pub seq: u64,
    pub sent_ns: u64,
    pub padding: [u8; size_of::<PlantState>() - SEQ_BYTES],
}

/// The peer's answer; as large as a [`ControlCommand`].
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("auvms::bench::Pong.v1")]
#[repr(C)]
pub struct Pong {
    pub seq: u64,
    pub ping_sent_ns: u64,
    pub padding: [u8; size_of::<ControlCommand>() - SEQ_BYTES],
}

const _: () = assert!(size_of::<Ping>() == size_of::<PlantState>());
const _: () = assert!(size_of::<Pong>() == size_of::<ControlCommand>());

/// Tells the peer to exit.
const STOP_SEQ: u64 = u64::MAX;
/// How long the measuring side waits for one answer before counting it lost.
const ANSWER_TIMEOUT: Duration = Duration::from_millis(100);
/// How long the peer may take to start and connect.
const CONNECT_TIMEOUT: Duration = Duration::from_secs(10);
/// A peer that hears nothing for this long assumes the measuring side is gone and exits.
const PEER_IDLE_TIMEOUT: Duration = Duration::from_secs(5);

/// How the two sides wait for each other.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Waiting {
    /// Spin on `receive()`, normal priority.
    BusyPoll,
    /// Sleep in an event listener, woken by the peer, SCHED_FIFO.
    EventDriven,
}

/// Why the ping-pong failed.
#[derive(Debug, thiserror::Error)]
pub enum IpcBenchError {
    #[error("iceoryx2: {what}: {cause}")]
    Iceoryx { what: &'static str, cause: String },
    #[error("starting the ping-pong peer {exe}: {source}")]
    SpawnPeer { exe: String, source: std::io::Error },
    #[error(
        "the ping-pong peer did not answer within {0:?} (its own error, if any, is printed above)"
    )]
    PeerSilent(Duration),
    #[error("the ping-pong measuring thread panicked")]
    Panicked,
}

fn iox<E: std::fmt::Debug>(what: &'static str) -> impl FnOnce(E) -> IpcBenchError {
    move |e| IpcBenchError::Iceoryx {
        what,
        cause: format!("{e:?}"),
    }
}

/// What a ping-pong run measured.
#[derive(Debug)]
pub struct PingPongRun {
    /// Ping sent to pong received, ns.
    pub round_trip: Histogram<u64>,
    /// Pings that got no answer within [`ANSWER_TIMEOUT`].
    pub lost: u64,
    /// RT set-up steps of the measuring thread that did not take effect.
    pub shortfall: Option<String>,
}

/// Runs the ping-pong for `duration` at the control rate: the measuring thread is set up with
/// `settings` (its priority dropped for busy-poll), the peer with `peer_settings`.
pub fn run(
    waiting: Waiting,
    rt: RtConfig,
    peer_rt: RtConfig,
    duration: Duration,
) -> Result<PingPongRun, IpcBenchError> {
    let prefix = format!(
        "auvms-bench-{}-{}-{}",
        std::process::id(),
        match waiting {
            Waiting::BusyPoll => "busy",
            Waiting::EventDriven => "event",
        },
        monotonic_ns()
    );
    let (rt, peer_rt) = match waiting {
        Waiting::BusyPoll => (without_fifo(rt), without_fifo(peer_rt)),
        Waiting::EventDriven => (rt, peer_rt),
    };
    let mut peer = spawn_peer(waiting, &prefix, &peer_rt)?;
    let result = std::thread::Builder::new()
        .name("bench-ping".into())
        .spawn(move || measure(waiting, &prefix, rt, duration))
        .map_err(|source| IpcBenchError::SpawnPeer {
            exe: "measuring thread".into(),
            source,
        })?
        .join()
        .map_err(|_| IpcBenchError::Panicked)
        .and_then(|r| r);
    if result.is_err() {
        // SAFETY: signalling our own child by its pid.
        unsafe { libc::kill(peer.id() as libc::pid_t, libc::SIGTERM) };
    }
    let _ = peer.wait();
    result
}

/// Busy-polling threads stay on the normal scheduler: a spinning SCHED_FIFO thread is
/// throttled by the kernel (about 50 ms every second).
fn without_fifo(rt: RtConfig) -> RtConfig {
    RtConfig {
        fifo_priority: 0,
        ..rt
    }
}

fn spawn_peer(waiting: Waiting, prefix: &str, rt: &RtConfig) -> Result<Child, IpcBenchError> {
    let exe = std::env::current_exe().map_err(|source| IpcBenchError::SpawnPeer {
        exe: "the current executable".into(),
        source,
    })?;
    let mut command = Command::new(&exe);
    command.args([
        "bench",
        "--ipc-peer",
        waiting_arg(waiting),
        "--ipc-prefix",
        prefix,
    ]);
    if let Some(cpu) = rt.cpu {
        command.args(["--cpu", &cpu.to_string()]);
    }
    command.args(["--priority", &rt.fifo_priority.to_string()]);
    command
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .spawn()
        .map_err(|source| IpcBenchError::SpawnPeer {
            exe: exe.display().to_string(),
            source,
        })
}

fn waiting_arg(waiting: Waiting) -> &'static str {
    match waiting {
        Waiting::BusyPoll => "busy-poll",
        Waiting::EventDriven => "event-driven",
    }
}

fn ping(seq: u64) -> Ping {
    Ping {
        seq,
        sent_ns: monotonic_ns(),
        padding: [0; size_of::<PlantState>() - SEQ_BYTES],
    }
}

fn measure(
    waiting: Waiting,
    prefix: &str,
    rt: RtConfig,
    duration: Duration,
) -> Result<PingPongRun, IpcBenchError> {
    let names = PairNames::new(prefix);
    let ports = PairPorts::<Ping, Pong>::open(
        &names.ping,
        &names.pong,
        &names.ping_event,
        &names.pong_event,
    )
    .map_err(iox("opening the ping-pong ports"))?;
    // Ports first, RT set-up second: mlockall then covers the shared memory just mapped.
    // Best effort never fails; shortfalls are reported with the figure.
    let guard = apply_to_current_thread(&rt, false).unwrap_or_default();

    // Until the peer has connected, pings are lost; repeat the first one until it answers.
    let connect_deadline = monotonic_ns() + CONNECT_TIMEOUT.as_nanos() as u64;
    loop {
        ports
            .send(&ping(0), waiting == Waiting::EventDriven)
            .map_err(iox("sending"))?;
        let wait_ns = monotonic_ns() + PERIOD_NS * 10;
        if ports
            .receive_until(waiting == Waiting::BusyPoll, wait_ns, |p| p.seq == 0)
            .map_err(iox("receiving"))?
            .is_some()
        {
            break;
        }
        if monotonic_ns() > connect_deadline {
            return Err(IpcBenchError::PeerSilent(CONNECT_TIMEOUT));
        }
    }

    let mut round_trip = latency_histogram();
    let mut lost = 0;
    let clock = MonotonicClock::new();
    let start_ns = clock.now_ns();
    // Ends on the wall clock, not after a number of pings: answers that take many periods
    // (a busy-poll peer descheduled by a loaded machine) must not stretch the step.
    let end_ns = start_ns + duration.as_nanos() as u64;
    let mut schedule = TickSchedule::new(start_ns + PERIOD_NS, PERIOD_NS);
    for seq in 1.. {
        let woke = clock.sleep_until_ns(schedule.next_deadline_ns());
        if woke >= end_ns {
            break;
        }
        schedule.advance(woke);
        let sent = ping(seq);
        ports
            .send(&sent, waiting == Waiting::EventDriven)
            .map_err(iox("sending"))?;
        let answer_deadline = sent.sent_ns + ANSWER_TIMEOUT.as_nanos() as u64;
        match ports
            .receive_until(waiting == Waiting::BusyPoll, answer_deadline, |p| {
                p.seq == seq
            })
            .map_err(iox("receiving"))?
        {
            Some(_) => record(&mut round_trip, monotonic_ns() - sent.sent_ns),
            None => lost += 1,
        }
    }
    ports
        .send(&ping(STOP_SEQ), waiting == Waiting::EventDriven)
        .map_err(iox("sending"))?;
    Ok(PingPongRun {
        round_trip,
        lost,
        shortfall: rt_shortfall(&rt, &guard),
    })
}

/// The peer's side (`auvms bench --ipc-peer ...`): answers every ping with a pong until told
/// to stop, or until the measuring side has been silent for [`PEER_IDLE_TIMEOUT`].
pub fn serve_peer(waiting: Waiting, prefix: &str, rt: RtConfig) -> Result<(), IpcBenchError> {
    let names = PairNames::new(prefix);
    let ports = PairPorts::<Pong, Ping>::open(
        &names.pong,
        &names.ping,
        &names.pong_event,
        &names.ping_event,
    )
    .map_err(iox("opening the ping-pong ports"))?;
    let _guard = apply_to_current_thread(&rt, false).unwrap_or_default();
    loop {
        let idle_deadline = monotonic_ns() + PEER_IDLE_TIMEOUT.as_nanos() as u64;
        let Some(ping) = ports
            .receive_until(waiting == Waiting::BusyPoll, idle_deadline, |_| true)
            .map_err(iox("receiving"))?
        else {
            return Ok(());
        };
        if ping.seq == STOP_SEQ {
            return Ok(());
        }
        let pong = Pong {
            seq: ping.seq,
            ping_sent_ns: ping.sent_ns,
            padding: [0; size_of::<ControlCommand>() - SEQ_BYTES],
        };
        ports
            .send(&pong, waiting == Waiting::EventDriven)
            .map_err(iox("sending"))?;
    }
}
