//! Timing summaries for `report.json`: percentiles of the per-tick timing the controller
//! publishes in its telemetry, recorded into HdrHistograms of the daemon's own shape.

use std::collections::BTreeMap;

use auvms_daemon::timing::{LoopGaps, StallEpisodes};
use hdrhistogram::Histogram;
use ipc_types::CommandMode;
use serde::{Deserialize, Serialize};

use crate::trace::Trace;

/// How a run was executed; decides which timing figures mean something.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Controller on its 1 kHz schedule, plant on its own 1 kHz loop, over IPC.
    Realtime,
    /// Both processes over IPC, no sleeping, the plant waits for each command.
    Lockstep,
    /// Plant and controller in one process, no IPC.
    Inprocess,
}

impl Mode {
    pub fn name(self) -> &'static str {
        match self {
            Self::Realtime => "realtime",
            Self::Lockstep => "lockstep",
            Self::Inprocess => "inprocess",
        }
    }
}

/// Percentiles of one timing figure, ns.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Percentiles {
    pub count: u64,
    pub p50: u64,
    pub p99: u64,
    pub p999: u64,
    pub max: u64,
}

impl Percentiles {
    pub fn of(histogram: &Histogram<u64>) -> Self {
        Self {
            count: histogram.len(),
            p50: histogram.value_at_quantile(0.5),
            p99: histogram.value_at_quantile(0.99),
            p999: histogram.value_at_quantile(0.999),
            max: histogram.max(),
        }
    }
}

/// The timing block of one controller's report. Figures a mode does not measure are left out:
/// wake-up latency only exists on a schedule (realtime), the round trip only over IPC.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimingReport {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wake_latency_ns: Option<Percentiles>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub round_trip_ns: Option<Percentiles>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compute_ns: Option<Percentiles>,
    pub missed_deadlines: u64,
    /// realtime: how much of the run was stalled, and how much of that the host took.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stalls: Option<StallReport>,
}

/// The stalls of a realtime run, so that a reader can tell lateness of the run's own from the
/// host's: the controller's ticks without a fresh state (in stretches, by length), its
/// fail-safe's ticks, the loop's periods by lateness, and the host's steal over the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StallReport {
    /// Stretches of ticks without a fresh state, by length (`"<=1ms"` ... `">1000ms"`).
    pub episodes: BTreeMap<String, u64>,
    pub degraded_ticks: u64,
    pub safe_ticks: u64,
    /// Loop periods (telemetry publish to publish) by how far past the nominal period they
    /// ran (`"<1ms"`, `"1-2ms"`, `"2-5ms"`, `"5-10ms"`, `"10-50ms"`, `">=50ms"`).
    pub loop_gaps: BTreeMap<String, u64>,
    /// The host's steal over the run, percent of all CPU time (`None`: not measured).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub host_steal_percent: Option<f64>,
}

impl StallReport {
    /// From the run's telemetry: a tick that repeats the last state answered had none fresh.
    pub fn of_trace(trace: &Trace) -> Self {
        let ticks = trace.ticks.as_slice();
        // The period: the smallest step of simulated time between ticks (a late tick answers
        // a state more than one period on).
        let period_ns = ticks
            .windows(2)
            .map(|w| w[1].sim_time_ns.saturating_sub(w[0].sim_time_ns))
            .filter(|&step| step > 0)
            .min()
            .unwrap_or(1_000_000);
        let mut episodes = StallEpisodes::default();
        let mut gaps = LoopGaps::default();
        let mut stale = 0;
        for w in ticks.windows(2) {
            gaps.count(
                w[1].header
                    .publish_time_ns
                    .saturating_sub(w[0].header.publish_time_ns),
                period_ns,
            );
            if w[1].state_seq == w[0].state_seq {
                stale += 1;
            } else if stale > 0 {
                episodes.count(stale, period_ns);
                stale = 0;
            }
        }
        if stale > 0 {
            episodes.count(stale, period_ns);
        }
        let in_mode = |mode: CommandMode| ticks.iter().filter(|t| t.mode == mode as u32).count();
        Self {
            episodes: episodes.labelled().collect(),
            degraded_ticks: in_mode(CommandMode::Degraded) as u64,
            safe_ticks: in_mode(CommandMode::Safe) as u64,
            loop_gaps: gaps.labelled().collect(),
            host_steal_percent: trace.host_steal.map(|s| s.steal_percent),
        }
    }

    /// The stretches without a fresh state.
    pub fn episode_count(&self) -> u64 {
        self.episodes.values().sum()
    }
}

/// The three histograms of one run, kept for the latency figure.
pub struct TimingHistograms {
    pub wake_latency_ns: Histogram<u64>,
    pub round_trip_ns: Histogram<u64>,
    pub compute_ns: Histogram<u64>,
}

/// The daemon's histogram shape.
fn histogram() -> Histogram<u64> {
    auvms_daemon::timing::new_histogram()
}

impl TimingHistograms {
    /// Records every tick's timing. A zero round trip means "not measured yet" (the first
    /// ticks, or a mode without IPC) and is skipped.
    pub fn from_trace(trace: &Trace) -> Self {
        let mut out = Self {
            wake_latency_ns: histogram(),
            round_trip_ns: histogram(),
            compute_ns: histogram(),
        };
        for tick in &trace.ticks {
            let t = &tick.timing;
            out.wake_latency_ns
                .saturating_record(t.wake_latency_ns.max(1) as u64);
            if t.round_trip_ns > 0 {
                out.round_trip_ns.saturating_record(t.round_trip_ns);
            }
            if t.compute_ns > 0 {
                out.compute_ns.saturating_record(t.compute_ns);
            }
        }
        out
    }

    /// The report block for `mode`.
    pub fn report(&self, mode: Mode, missed_deadlines: u64) -> TimingReport {
        let nonempty = |h: &Histogram<u64>| (!h.is_empty()).then(|| Percentiles::of(h));
        TimingReport {
            wake_latency_ns: match mode {
                Mode::Realtime => nonempty(&self.wake_latency_ns),
                Mode::Lockstep | Mode::Inprocess => None,
            },
            round_trip_ns: match mode {
                Mode::Realtime | Mode::Lockstep => nonempty(&self.round_trip_ns),
                Mode::Inprocess => None,
            },
            compute_ns: nonempty(&self.compute_ns),
            missed_deadlines,
            stalls: None,
        }
    }
}

/// Missed deadlines of a run: the controller's running count at its last tick.
pub fn missed_deadlines(trace: &Trace) -> u64 {
    trace.ticks.last().map_or(0, |t| t.timing.missed_deadlines)
}
