//! Faults the plant can inject into its own run, for tests and demos of the controller's
//! fault handling (`auvms-plant serve --inject FAULT`, repeatable).
//!
//! `T` and `DURATION` are seconds of run time (simulated time, `seq * period`):
//! * `nan@T[:DURATION]`: from `T` on, for `DURATION` (default [`DEFAULT_NAN_DURATION_S`]),
//!   every published state carries a NaN in `q[0]` and the `FAULT_INJECTED` flag; the
//!   simulation itself stays intact.
//! * `freeze@T:DURATION`: at `T` the loop stops for `DURATION` of wall-clock time, publishing
//!   nothing, as a hung process would; then it resumes where it was.
//! * `exit@T`: at `T` the process ends at once with [`CRASH_EXIT_CODE`], releasing nothing,
//!   as a crash would.

use std::str::FromStr;

/// How long `nan@T` corrupts the states when no duration is given: long enough for any
/// `stale_after_ticks` up to 10 at 1 kHz.
pub const DEFAULT_NAN_DURATION_S: f64 = 0.01;
/// The exit code of `exit@T`.
pub const CRASH_EXIT_CODE: i32 = 70;

/// One injected fault.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fault {
    Nan { at_s: f64, duration_s: f64 },
    Freeze { at_s: f64, duration_s: f64 },
    Exit { at_s: f64 },
}

impl Fault {
    fn at_s(&self) -> f64 {
        match *self {
            Self::Nan { at_s, .. } | Self::Freeze { at_s, .. } | Self::Exit { at_s } => at_s,
        }
    }
}

const FORMS: &str = "allowed: nan@T[:DURATION], freeze@T:DURATION, exit@T (seconds, finite, >= 0)";

fn seconds(text: &str, what: &str, whole: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!(
            "--inject {whole}: {what} {text:?} is not a time; {FORMS}"
        )),
    }
}

impl FromStr for Fault {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (kind, timing) = s
            .split_once('@')
            .ok_or_else(|| format!("--inject {s}: no @T; {FORMS}"))?;
        let (at, duration) = match timing.split_once(':') {
            Some((at, d)) => (at, Some(d)),
            None => (timing, None),
        };
        let at_s = seconds(at, "T", s)?;
        let duration_s = duration.map(|d| seconds(d, "DURATION", s)).transpose()?;
        match (kind, duration_s) {
            ("nan", d) => Ok(Self::Nan {
                at_s,
                duration_s: d.unwrap_or(DEFAULT_NAN_DURATION_S),
            }),
            ("freeze", Some(duration_s)) => Ok(Self::Freeze { at_s, duration_s }),
            ("freeze", None) => Err(format!("--inject {s}: freeze needs :DURATION; {FORMS}")),
            ("exit", None) => Ok(Self::Exit { at_s }),
            ("exit", Some(_)) => Err(format!("--inject {s}: exit takes no duration; {FORMS}")),
            (other, _) => Err(format!("--inject {s}: unknown fault {other:?}; {FORMS}")),
        }
    }
}

/// The form [`Fault::from_str`] reads, so a fault can be passed on to `auvms-plant`.
impl std::fmt::Display for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Self::Nan { at_s, duration_s } => write!(f, "nan@{at_s}:{duration_s}"),
            Self::Freeze { at_s, duration_s } => write!(f, "freeze@{at_s}:{duration_s}"),
            Self::Exit { at_s } => write!(f, "exit@{at_s}"),
        }
    }
}

/// What the faults ask of one tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TickFaults {
    /// Publish this tick's state with a NaN.
    pub corrupt_state: bool,
    /// Stop for this long (wall clock) before the tick, ns.
    pub freeze_ns: u64,
    /// End the process now.
    pub crash: bool,
}

/// The faults of a run and which one-shot faults have fired. Built before the loop; asking it
/// does not allocate.
#[derive(Debug, Clone, Default)]
pub struct FaultPlan {
    faults: Vec<(Fault, bool)>,
}

impl FaultPlan {
    pub fn new(faults: &[Fault]) -> Self {
        Self {
            faults: faults.iter().map(|&f| (f, false)).collect(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.faults.is_empty()
    }

    /// The faults due at run time `t_s`.
    pub fn at(&mut self, t_s: f64) -> TickFaults {
        let mut tick = TickFaults::default();
        for (fault, fired) in &mut self.faults {
            if t_s < fault.at_s() {
                continue;
            }
            match *fault {
                Fault::Nan { at_s, duration_s } => {
                    tick.corrupt_state |= t_s < at_s + duration_s;
                }
                Fault::Freeze { duration_s, .. } if !*fired => {
                    *fired = true;
                    tick.freeze_ns += (duration_s * 1e9).round() as u64;
                }
                Fault::Exit { .. } => tick.crash = true,
                Fault::Freeze { .. } => {}
            }
        }
        tick
    }
}

/// Ends the process at once, without unwinding, flushing or releasing shared memory: what a
/// crash leaves behind is what the peer must cope with.
pub fn crash() -> ! {
    // SAFETY: `_exit` is always safe to call; nothing after it runs.
    unsafe { libc::_exit(CRASH_EXIT_CODE) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fault_reads_back_from_its_text() {
        for text in ["nan@2.5:0.02", "freeze@7:0.01", "exit@12"] {
            let fault: Fault = text.parse().unwrap();
            assert_eq!(fault.to_string().parse::<Fault>(), Ok(fault), "{text}");
        }
    }

    #[test]
    fn the_three_forms_parse() {
        assert_eq!(
            "nan@1.5".parse::<Fault>(),
            Ok(Fault::Nan {
                at_s: 1.5,
                duration_s: DEFAULT_NAN_DURATION_S
            })
        );
        assert_eq!(
            "freeze@2:0.25".parse::<Fault>(),
            Ok(Fault::Freeze {
                at_s: 2.0,
                duration_s: 0.25
            })
        );
        assert_eq!("exit@3".parse::<Fault>(), Ok(Fault::Exit { at_s: 3.0 }));
    }

    #[test]
    fn a_freeze_without_duration_is_refused_with_the_allowed_forms() {
        let error = "freeze@2".parse::<Fault>().unwrap_err();
        assert!(
            error.contains("freeze needs :DURATION") && error.contains("allowed"),
            "{error}"
        );
    }

    #[test]
    fn a_negative_time_is_refused() {
        assert!("nan@-1".parse::<Fault>().is_err());
        assert!("exit@inf".parse::<Fault>().is_err());
        assert!("melt@1".parse::<Fault>().is_err());
    }

    #[test]
    fn nan_corrupts_only_its_window() {
        let mut plan = FaultPlan::new(&[Fault::Nan {
            at_s: 1.0,
            duration_s: 0.5,
        }]);
        assert!(!plan.at(0.999).corrupt_state);
        assert!(plan.at(1.0).corrupt_state);
        assert!(plan.at(1.499).corrupt_state);
        assert!(!plan.at(1.5).corrupt_state);
    }

    #[test]
    fn a_freeze_fires_once() {
        let mut plan = FaultPlan::new(&[Fault::Freeze {
            at_s: 1.0,
            duration_s: 0.2,
        }]);
        assert_eq!(plan.at(0.5).freeze_ns, 0);
        assert_eq!(plan.at(1.001).freeze_ns, 200_000_000);
        assert_eq!(plan.at(1.002).freeze_ns, 0);
    }
}
