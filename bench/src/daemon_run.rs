//! The daemon step: a realtime run of the real `auvms-controller` against the real
//! `auvms-plant serve`, over iceoryx2 under a service prefix of its own, then the run's wake-up
//! latency and round trip read back from the `.hlog` interval logs the daemon writes.
//!
//! The controller runs on the measuring core, the plant on the other one, both with the
//! benchmark's SCHED_FIFO priority, the placement of the IPC baseline.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use auvms_daemon::timing::files::{hlog_name, read_interval_log, ReadLogError};
use auvms_daemon::timing::Metric;
use auvms_process::{sibling_binary, ChildProcess, FindError, SpawnError, WaitError};
use auvms_runner::{CONTROLLER_BIN, PLANT_BIN};
use hdrhistogram::Histogram;

/// The scenario both processes run, cut to the step's length.
const SCENARIO: &str = "task1";
/// Beyond the run's own length: start-up, the end of the run, writing the files.
const GRACE: Duration = Duration::from_secs(30);

/// Why the daemon step failed.
#[derive(Debug, thiserror::Error)]
pub enum DaemonRunError {
    #[error(transparent)]
    MissingBinary(#[from] FindError),
    #[error(transparent)]
    Start(#[from] SpawnError),
    /// A process did not finish in time (it is stopped), or could not be waited for.
    #[error(transparent)]
    Wait(#[from] WaitError),
    #[error("{what} {path}: {source}")]
    Io {
        what: &'static str,
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{exe} exited with {status}: {last_line}")]
    Failed {
        exe: String,
        status: String,
        last_line: String,
    },
    #[error("no run folder (run-*) with timing files in {0}")]
    NoRun(PathBuf),
    #[error("scenario {SCENARIO}: {0}")]
    Scenario(#[from] auvms_config::ConfigError),
    #[error(transparent)]
    Log(#[from] ReadLogError),
}

/// The bounded spins of a realtime run (`[wait] state_spin_us` of the controller,
/// `[wait] command_spin_us` of the plant), and the controller's `phase_lead_us` that goes with
/// them; `None` in [`DaemonPlacement::spin`] runs the shipped defaults (no spin).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Spin {
    pub phase_lead_us: u64,
    pub state_spin_us: u64,
    pub command_spin_us: u64,
}

impl Spin {
    /// What the bench measures: wake 50 us before the plant's tick (more than the two loops'
    /// wake-up latencies differ at the median on this VM), spin up to 150 us for the state
    /// (the plant's own wake-up and step land inside it), and the plant spins up to 30 us for
    /// the answer.
    pub const BENCH: Self = Self {
        phase_lead_us: 50,
        state_spin_us: 150,
        command_spin_us: 30,
    };
}

/// CPU time (user + system) of a process over its whole life, s, and its share of the run.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct CpuUse {
    pub cpu_s: f64,
    /// `cpu_s` over the run's simulated length, %.
    pub percent: f64,
}

/// What the daemon's run measured, ns.
pub struct DaemonRun {
    /// Controller wake-up minus its deadline.
    pub wake_latency: Histogram<u64>,
    /// State k published to command k received, at the plant.
    pub round_trip: Histogram<u64>,
    /// The folder with the daemon's own files (`timing.json`, `.hlog`, `.hgrm`).
    pub timing_dir: PathBuf,
    /// CPU time of each process, start-up included (the same in every variant of the step).
    pub controller_cpu: CpuUse,
    pub plant_cpu: CpuUse,
    /// Deadlines the controller missed (`timing.json`).
    pub missed_deadlines: u64,
    /// The run's stalls as its `summary.json` records them: loop periods by lateness, the
    /// stretches without a fresh state by length, the host's steal over the run, percent.
    pub stalls: RunStalls,
}

/// A run's stalls, from its `summary.json` (empty where it could not be read).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunStalls {
    pub loop_gaps: std::collections::BTreeMap<String, u64>,
    pub stall_episodes: std::collections::BTreeMap<String, u64>,
    pub host_steal_percent: Option<f64>,
}

impl RunStalls {
    /// Read from `summary.json` in `timing_dir`.
    pub fn read(timing_dir: &Path) -> Self {
        let json = std::fs::read_to_string(timing_dir.join("summary.json"))
            .ok()
            .and_then(|text| serde_json::from_str::<serde_json::Value>(&text).ok())
            .unwrap_or_default();
        let counts = |key: &str| {
            json[key]
                .as_object()
                .map(|m| {
                    m.iter()
                        .filter_map(|(k, v)| Some((k.clone(), v.as_u64()?)))
                        .collect()
                })
                .unwrap_or_default()
        };
        Self {
            loop_gaps: counts("loop_gaps"),
            stall_episodes: counts("stall_episodes"),
            host_steal_percent: json["host_steal"]["steal_percent"].as_f64(),
        }
    }
}

/// Where the step runs: cores, priority, files.
pub struct DaemonPlacement<'a> {
    pub controller_cpu: usize,
    pub plant_cpu: usize,
    pub fifo_priority: u8,
    /// A fresh folder for the configs and the timing files.
    pub work_dir: &'a Path,
    pub prefix: &'a str,
    /// Bounded spins for the state and the command; `None`: the shipped defaults.
    pub spin: Option<Spin>,
}

/// CPU time (user + system) of this process's children that have been waited for, s.
fn children_cpu_s() -> f64 {
    // SAFETY: getrusage writes one rusage struct, which lives on this stack.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: a valid pointer to that struct.
    unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut usage) };
    let s = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    s(usage.ru_utime) + s(usage.ru_stime)
}

/// Runs the plant for `duration` of realtime simulation against a controller started first.
pub fn run(placement: &DaemonPlacement, duration: Duration) -> Result<DaemonRun, DaemonRunError> {
    run_with_plant_on(placement, placement.prefix, duration)
}

/// [`run`] with the plant on `plant_prefix` instead of the controller's prefix (something else
/// carries the messages between the two: the bridge step).
pub fn run_with_plant_on(
    placement: &DaemonPlacement,
    plant_prefix: &str,
    duration: Duration,
) -> Result<DaemonRun, DaemonRunError> {
    let controller_exe = sibling_binary(CONTROLLER_BIN)?;
    let plant_exe = sibling_binary(PLANT_BIN)?;
    let files = StepFiles::write(placement, duration)?;
    let work = placement.work_dir;
    // Both are stopped (SIGTERM, then SIGKILL) if anything below fails.
    let mut controller = ChildProcess::spawn(
        Command::new(&controller_exe)
            .arg("--config")
            .arg(&files.controller_config)
            .args([
                "--mode",
                "realtime",
                "--prefix",
                placement.prefix,
                "--runs",
                "1",
            ])
            .arg("--scenario")
            .arg(&files.scenario)
            .arg("--output-dir")
            .arg(&files.timing_root),
        &work.join("controller.log"),
    )?;
    let mut plant = ChildProcess::spawn(
        Command::new(&plant_exe)
            .arg("serve")
            .arg("--config")
            .arg(&files.plant_config)
            .args(["--mode", "realtime", "--prefix", plant_prefix])
            .arg("--scenario")
            .arg(&files.scenario),
        &work.join("plant.log"),
    )?;
    let [plant_cpu, controller_cpu] = wait_for_both(&mut plant, &mut controller, duration)?;
    let timing_dir = latest_run_dir(&files.timing_root)?;
    Ok(DaemonRun {
        wake_latency: read_interval_log(&timing_dir.join(hlog_name(Metric::WakeLatency)))?,
        round_trip: read_interval_log(&timing_dir.join(hlog_name(Metric::RoundTrip)))?,
        missed_deadlines: missed_deadlines(&timing_dir),
        stalls: RunStalls::read(&timing_dir),
        timing_dir,
        controller_cpu,
        plant_cpu,
    })
}

/// The files of one daemon step, in its work folder.
struct StepFiles {
    controller_config: PathBuf,
    plant_config: PathBuf,
    scenario: PathBuf,
    /// Where the daemon writes its runs' timing files.
    timing_root: PathBuf,
}

impl StepFiles {
    /// Writes both processes' configs (their RT settings, and the spins if any) and the
    /// scenario cut to `duration`.
    fn write(placement: &DaemonPlacement, duration: Duration) -> Result<Self, DaemonRunError> {
        let work = placement.work_dir;
        let io = |what, path: &Path| {
            let path = path.to_owned();
            move |source| DaemonRunError::Io { what, path, source }
        };
        std::fs::create_dir_all(work).map_err(io("creating", work))?;
        let controller_config = work.join("controller.toml");
        let plant_config = work.join("plant.toml");
        let rt_table = |cpu: usize| {
            format!(
                "[rt]\nfifo_priority = {}\ncpu = {cpu}\n",
                placement.fifo_priority
            )
        };
        let (controller_spin, plant_spin) = match placement.spin {
            Some(spin) => (
                format!(
                    "[thresholds]\nphase_lead_us = {}\n[wait]\nstate_spin_us = {}\n",
                    spin.phase_lead_us, spin.state_spin_us
                ),
                format!("[wait]\ncommand_spin_us = {}\n", spin.command_spin_us),
            ),
            None => (String::new(), String::new()),
        };
        std::fs::write(
            &controller_config,
            rt_table(placement.controller_cpu) + &controller_spin,
        )
        .map_err(io("writing", &controller_config))?;
        std::fs::write(&plant_config, rt_table(placement.plant_cpu) + &plant_spin)
            .map_err(io("writing", &plant_config))?;
        let scenario = work.join("scenario.toml");
        std::fs::write(&scenario, scenario_of_length(duration)?)
            .map_err(io("writing", &scenario))?;
        Ok(Self {
            controller_config,
            plant_config,
            scenario,
            timing_root: work.join("timing"),
        })
    }
}

/// Waits for the plant to end the run and the daemon, started with `--runs 1`, to exit right
/// after it; returns each one's CPU use, `[plant, controller]`: what the children's total grew
/// by when it was reaped.
fn wait_for_both(
    plant: &mut ChildProcess,
    controller: &mut ChildProcess,
    duration: Duration,
) -> Result<[CpuUse; 2], DaemonRunError> {
    let mut cpu = [CpuUse::default(); 2];
    for (i, (process, timeout)) in [(plant, duration + GRACE), (controller, GRACE)]
        .into_iter()
        .enumerate()
    {
        let before = children_cpu_s();
        let status = process.wait_exit(timeout)?;
        if !status.success() {
            return Err(DaemonRunError::Failed {
                exe: process.name().into(),
                status: status.to_string(),
                last_line: process.last_log_line(),
            });
        }
        let cpu_s = children_cpu_s() - before;
        cpu[i] = CpuUse {
            cpu_s,
            percent: 100.0 * cpu_s / duration.as_secs_f64(),
        };
    }
    Ok(cpu)
}

/// Deadlines the controller missed in the run, from its `timing.json` (0 if unreadable).
fn missed_deadlines(timing_dir: &Path) -> u64 {
    std::fs::read_to_string(timing_dir.join("timing.json"))
        .ok()
        .and_then(|text| serde_json::from_str::<serde_json::Value>(&text).ok())
        .and_then(|json| json["missed_deadlines"].as_u64())
        .unwrap_or(0)
}

/// The scenario (TOML) a daemon step of `duration` runs: Task I lasting `duration`, with the
/// payload events that fit into it (the plant refuses a scenario whose events lie beyond its
/// end).
pub fn scenario_of_length(duration: Duration) -> Result<String, DaemonRunError> {
    let mut scenario = auvms_scenario::load_scenario(SCENARIO)?;
    let length_s = duration.as_secs_f64();
    scenario.name = format!("bench-{SCENARIO}");
    scenario.duration_s = length_s;
    scenario
        .payload
        .retain(|p| p.attach_s <= length_s && p.detach_s.is_none_or(|d| d <= length_s));
    Ok(toml::to_string(&scenario).expect("a scenario serialises to TOML"))
}

fn latest_run_dir(root: &Path) -> Result<PathBuf, DaemonRunError> {
    let entries = std::fs::read_dir(root).map_err(|_| DaemonRunError::NoRun(root.to_owned()))?;
    entries
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("run-"))
                && p.join("timing.json").is_file()
        })
        .max_by_key(|p| p.metadata().and_then(|m| m.modified()).ok())
        .ok_or_else(|| DaemonRunError::NoRun(root.to_owned()))
}
