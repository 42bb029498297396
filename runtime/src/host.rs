//! How much of a run's time the host took away: the steal time of a virtual machine's CPUs
//! (`/proc/stat`), so that a run's report can tell lateness of its own from the host's.
//!
//! Read before and after a run, never by a loop: it is a file read.

use serde::Serialize;

/// The system-wide CPU time counters of `/proc/stat`'s `cpu` line, in clock ticks
/// (`USER_HZ`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CpuTimes {
    /// All ten fields summed (user, nice, system, idle, iowait, irq, softirq, steal, guest,
    /// guest_nice; guest time is also counted in user, as the kernel does).
    pub total_ticks: u64,
    /// The eighth field: time the hypervisor ran something else while a virtual CPU wanted to
    /// run.
    pub steal_ticks: u64,
}

/// The host's steal over an interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HostSteal {
    /// Steal over all CPUs, s (clock ticks / `USER_HZ`).
    pub steal_s: f64,
    /// Steal as a share of all CPU time in the interval, percent.
    pub steal_percent: f64,
}

impl CpuTimes {
    /// The `cpu` line of `/proc/stat`'s text; `None` without one (or a malformed one). Kernels
    /// before 2.6.11 have no steal field: 0 then.
    pub fn parse(proc_stat: &str) -> Option<Self> {
        let line = proc_stat
            .lines()
            .find(|l| l.split_whitespace().next() == Some("cpu"))?;
        let fields: Vec<u64> = line
            .split_whitespace()
            .skip(1)
            .map(str::parse)
            .collect::<Result<_, _>>()
            .ok()?;
        if fields.len() < 4 {
            return None;
        }
        // guest and guest_nice are already in user and nice.
        let counted = &fields[..fields.len().min(8)];
        Some(Self {
            total_ticks: counted.iter().sum(),
            steal_ticks: fields.get(7).copied().unwrap_or(0),
        })
    }

    /// This machine's counters now; `None` where `/proc/stat` cannot be read.
    pub fn now() -> Option<Self> {
        Self::parse(&std::fs::read_to_string("/proc/stat").ok()?)
    }

    /// The steal from `self` to `later`, with `ticks_per_s` clock ticks a second.
    pub fn steal_until(&self, later: &Self, ticks_per_s: f64) -> HostSteal {
        let total = later.total_ticks.saturating_sub(self.total_ticks);
        let steal = later.steal_ticks.saturating_sub(self.steal_ticks);
        HostSteal {
            steal_s: steal as f64 / ticks_per_s,
            steal_percent: if total == 0 {
                0.0
            } else {
                100.0 * steal as f64 / total as f64
            },
        }
    }
}

/// `USER_HZ`, the unit of `/proc/stat` (100 on every Linux but a few exotic builds).
pub fn clock_ticks_per_s() -> f64 {
    // SAFETY: sysconf only reads a system constant; it has no preconditions.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    if hz > 0 {
        hz as f64
    } else {
        100.0
    }
}

/// The steal since `start` (taken with [`CpuTimes::now`]), if both reads worked.
pub fn steal_since(start: Option<CpuTimes>) -> Option<HostSteal> {
    Some(start?.steal_until(&CpuTimes::now()?, clock_ticks_per_s()))
}

#[cfg(test)]
mod tests {
    use super::*;

    const BEFORE: &str = "cpu  2125744 536 204947 187071 3814 0 3013 18830 0 0\n\
                          cpu0 1060854 275 98833 100243 1359 0 803 9209 0 0\n\
                          intr 1 2 3\n";
    const AFTER: &str = "cpu  2125844 536 204967 187101 3814 0 3013 18880 7 0\n";

    #[test]
    fn the_aggregate_cpu_line_is_read_not_a_per_cpu_one() {
        let t = CpuTimes::parse(BEFORE).unwrap();
        assert_eq!(t.steal_ticks, 18830);
        assert_eq!(
            t.total_ticks,
            2125744 + 536 + 204947 + 187071 + 3814 + 3013 + 18830
        );
    }

    #[test]
    fn steal_over_an_interval_is_its_share_of_all_cpu_time() {
        let (a, b) = (
            CpuTimes::parse(BEFORE).unwrap(),
            CpuTimes::parse(AFTER).unwrap(),
        );
        // 200 ticks passed (guest time not counted twice), 50 of them stolen.
        let steal = a.steal_until(&b, 100.0);
        assert_eq!(steal.steal_s, 0.5);
        assert_eq!(steal.steal_percent, 25.0);
    }

    #[test]
    fn an_old_kernel_without_steal_and_garbage_are_handled() {
        let old = CpuTimes::parse("cpu 10 0 5 85\n").unwrap();
        assert_eq!((old.total_ticks, old.steal_ticks), (100, 0));
        assert_eq!(CpuTimes::parse("intr 1 2\n"), None);
        assert_eq!(CpuTimes::parse("cpu 1 x 3 4\n"), None);
        assert_eq!(CpuTimes::parse("cpu 1 2\n"), None);
        let a = CpuTimes::parse("cpu 10 0 5 85\n").unwrap();
        assert_eq!(a.steal_until(&a, 100.0).steal_percent, 0.0);
    }

    #[test]
    fn this_machine_has_readable_counters() {
        let now = CpuTimes::now().expect("/proc/stat on Linux");
        assert!(now.total_ticks > 0);
        assert!(steal_since(Some(now)).is_some());
    }
}
