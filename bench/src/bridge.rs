//! The bridge step of `auvms bench --bridge`: the daemon step again, with the plant and the
//! controller on two "hosts" — two service prefixes, each with its own `auvms-bridge`, linked
//! over Zenoh on a loopback port — so that the project's round trip (state k published to
//! command k received, at the plant) across the bridges is measured in the same run, and on
//! the same cores, as the shared-memory one.
//!
//! The bridges run on the normal scheduler, unpinned: they are not real-time loops (Zenoh's
//! tokio threads), and that is how a deployment would run them.

use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::Command;

use auvms_process::{sibling_binary, ChildProcess};
use std::time::{Duration, Instant};

use super::daemon_run::{self, DaemonPlacement, DaemonRun, DaemonRunError};

const BRIDGE_EXE: &str = "auvms-bridge";
/// How long the two bridges may take to find each other.
const LINK_UP_WITHIN: Duration = Duration::from_secs(20);
const POLL: Duration = Duration::from_millis(20);

/// Why the bridge step failed.
#[derive(Debug, thiserror::Error)]
pub enum BridgeBenchError {
    #[error("{0} (build it: cargo build --release -p auvms-bridge)")]
    MissingBinary(auvms_process::FindError),
    #[error("no free loopback port for the link: {0}")]
    Port(std::io::Error),
    #[error("starting {BRIDGE_EXE}: {0}")]
    Start(String),
    #[error("the bridges did not link up within {LINK_UP_WITHIN:?}; see {0}")]
    NoLink(PathBuf),
    #[error(transparent)]
    Daemon(#[from] DaemonRunError),
}

/// What the bridge step measured.
pub struct BridgeRun {
    /// The daemon's run across the bridges.
    pub daemon: DaemonRun,
    /// Each bridge's last log line of counts (`stopped: state: ...`), when it wrote one.
    pub counts: Vec<String>,
}

/// A bridge process, stopped (SIGTERM, then SIGKILL) when dropped.
struct BridgeProcess(ChildProcess);

impl BridgeProcess {
    fn start(exe: &Path, args: &[&str], log: PathBuf) -> Result<Self, BridgeBenchError> {
        ChildProcess::spawn(Command::new(exe).args(args), &log)
            .map(Self)
            .map_err(|e| BridgeBenchError::Start(e.to_string()))
    }

    fn log_text(&self) -> String {
        self.0.log()
    }

    /// SIGTERM, wait, and the last counts it logged.
    fn stop(mut self) -> Option<String> {
        let _ = self.0.stop();
        let text = self.log_text();
        text.lines()
            .rev()
            .find_map(|line| line.split_once("stopped: ").map(|(_, c)| c.to_owned()))
    }
}

fn free_loopback_port() -> Result<u16, BridgeBenchError> {
    let listener = TcpListener::bind("127.0.0.1:0").map_err(BridgeBenchError::Port)?;
    Ok(listener
        .local_addr()
        .map_err(BridgeBenchError::Port)?
        .port())
}

/// The daemon step with the plant on `{prefix}-a`, the controller on `{prefix}-b`, and a
/// bridge on each, for `duration`.
pub fn run(placement: &DaemonPlacement, duration: Duration) -> Result<BridgeRun, BridgeBenchError> {
    let exe = sibling_binary(BRIDGE_EXE).map_err(BridgeBenchError::MissingBinary)?;
    std::fs::create_dir_all(placement.work_dir)
        .map_err(|e| BridgeBenchError::Start(format!("{}: {e}", placement.work_dir.display())))?;
    let plant_prefix = format!("{}-a", placement.prefix);
    let controller_prefix = format!("{}-b", placement.prefix);
    let endpoint = format!("tcp/127.0.0.1:{}", free_loopback_port()?);
    let bridge = |side: &str, prefix: &str, endpoint_flag: &str, log: &str| {
        BridgeProcess::start(
            &exe,
            &[
                "--side",
                side,
                "--prefix",
                prefix,
                "--name",
                placement.prefix,
                endpoint_flag,
                &endpoint,
            ],
            placement.work_dir.join(log),
        )
    };
    let plant_side = bridge("plant", &plant_prefix, "--listen", "bridge-plant.log")?;
    let controller_side = bridge(
        "controller",
        &controller_prefix,
        "--connect",
        "bridge-controller.log",
    )?;
    let start = Instant::now();
    while !(plant_side.log_text().contains("link up")
        && controller_side.log_text().contains("link up"))
    {
        if start.elapsed() > LINK_UP_WITHIN {
            return Err(BridgeBenchError::NoLink(
                controller_side.0.log_path().to_owned(),
            ));
        }
        std::thread::sleep(POLL);
    }

    let controller_placement = DaemonPlacement {
        prefix: &controller_prefix,
        ..*placement
    };
    let daemon = daemon_run::run_with_plant_on(&controller_placement, &plant_prefix, duration)?;
    let counts = [plant_side.stop(), controller_side.stop()]
        .into_iter()
        .flatten()
        .collect();
    Ok(BridgeRun { daemon, counts })
}
