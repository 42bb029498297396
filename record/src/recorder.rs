//! The live recorder (`auvms record`): attaches to a live deployment as an observer and writes
//! every state, command and telemetry message to an MCAP file until SIGINT or SIGTERM (or the
//! recording's time limit).
//!
//! The observer's subscribers hold 2 s of each service, so a poll every few milliseconds loses
//! nothing; the file is written as it grows (see [`crate::mcap`]), and on a signal the summary is
//! written so that the file is complete.

use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use auvms_ipc::ObserverPorts;
use ipc_types::ServiceNames;

use crate::mcap::{McapError, McapLog};

/// Idle poll of the recorder: far inside the observer's 2 s buffers.
const POLL: Duration = Duration::from_millis(2);

/// What to record, and for how long.
#[derive(Debug, Clone)]
pub struct Recording {
    /// Service prefix of the deployment to record.
    pub prefix: String,
    /// The MCAP file to write (created or truncated).
    pub out: PathBuf,
    /// Stop after this many seconds, in (0, 1e7] (`None`: until SIGINT or SIGTERM).
    pub seconds: Option<f64>,
}

/// Why recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("--prefix {0:?}: {1}")]
    Prefix(String, ipc_types::ServiceNameError),
    #[error("--seconds {0}: allowed: (0, 1e7]")]
    Seconds(f64),
    #[error(transparent)]
    Ipc(#[from] auvms_ipc::IpcError),
    #[error("receiving from the deployment failed: {0}")]
    Receive(#[from] auvms_ipc::ReceiveFailed),
    #[error(transparent)]
    Mcap(#[from] McapError),
    #[error("installing the SIGINT / SIGTERM handler: {0}")]
    Signal(std::io::Error),
}

/// How many messages of each kind a recording holds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Recorded {
    pub states: u64,
    pub commands: u64,
    pub telemetry: u64,
}

/// Records until stopped; returns the counts.
pub fn record(args: &Recording) -> Result<Recorded, RecordError> {
    let names =
        ServiceNames::new(&args.prefix).map_err(|e| RecordError::Prefix(args.prefix.clone(), e))?;
    let limit = match args.seconds {
        Some(s) if s.is_finite() && s > 0.0 && s <= 1e7 => Some(Duration::from_secs_f64(s)),
        Some(s) => return Err(RecordError::Seconds(s)),
        None => None,
    };
    auvms_runtime::shutdown::install_handler().map_err(RecordError::Signal)?;
    let stop = auvms_runtime::shutdown::flag();
    let ports = ObserverPorts::open(&names, "auvms-record")?;
    let mut log = McapLog::create(&args.out)?;
    let mut counts = Recorded::default();
    let started = Instant::now();
    tracing::info!("recording {} into {}", names.prefix(), args.out.display());
    loop {
        let done = stop.load(Ordering::Relaxed) || limit.is_some_and(|l| started.elapsed() >= l);
        // Collect first, write second: the writer's errors must not leave samples behind in
        // the buffers, and one drain per service keeps the three in step.
        let mut states = Vec::new();
        let mut commands = Vec::new();
        let mut telemetry = Vec::new();
        ports.drain_states(|s| states.push(*s))?;
        ports.drain_commands(|c| commands.push(*c))?;
        ports.drain_telemetry(|t| telemetry.push(*t))?;
        for s in &states {
            log.state(s)?;
        }
        for c in &commands {
            log.command(c)?;
        }
        for t in &telemetry {
            log.telemetry(t)?;
        }
        counts.states += states.len() as u64;
        counts.commands += commands.len() as u64;
        counts.telemetry += telemetry.len() as u64;
        if done {
            break;
        }
        std::thread::sleep(POLL);
    }
    log.finish()?;
    Ok(counts)
}
