//! The graded fail-safe: what the controller does while no fresh state comes.
//!
//! ```text
//! NORMAL   --stale_after_ticks stale ticks in a row-->  DEGRADED  (the law on the observers'
//!                                                                   prediction, no correction)
//! DEGRADED --degraded_max_ms since it began-------->    SAFE      (a ramp over safe_ramp_ms from
//!                                                                   the last command to the
//!                                                                   safe command, then held;
//!                                                                   it starts when DEGRADED
//!                                                                   ran out)
//! DEGRADED, SAFE --a fresh state-->                     NORMAL    (bumpless: see `tick`)
//! ```
//!
//! Before `stale_after_ticks` the loop publishes nothing and the plant holds the last command.
//! `degraded_max_ms = 0` goes from NORMAL to SAFE at once, `safe_ramp_ms = 0` steps to the
//! safe command. A non-finite command is SAFE at once, with zero force and no ramp.
//!
//! [`FailSafe`] is a plain state machine over an explicit clock input (`now_ns`, the tick's
//! time): it decides, the tick acts. It allocates nothing and holds only finite commands.

use ipc_types::{CommandMode, CHANNELS};
use serde::{Deserialize, Serialize};

/// The command SAFE ramps to and holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SafeCommand {
    /// Zero force on every channel.
    Zero,
    /// Zero hull wrench; each arm joint holds against the nominal model's weight and buoyancy
    /// at the last measured configuration (an arm left at zero torque falls under its load).
    #[default]
    Hold,
}

impl std::fmt::Display for SafeCommand {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Zero => "zero",
            Self::Hold => "hold",
        })
    }
}

/// The fail-safe's timing, in the loop's units.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FailSafeSettings {
    /// Stale ticks in a row before DEGRADED (`thresholds.stale_after_ticks`).
    pub stale_after_ticks: u32,
    /// The longest DEGRADED lasts, ns (`failsafe.degraded_max_ms`).
    pub degraded_max_ns: u64,
    /// The ramp from the last command to the safe command, ns (`failsafe.safe_ramp_ms`).
    pub safe_ramp_ns: u64,
}

/// What a tick without a fresh state does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stale {
    /// Publish nothing: the plant holds the last command.
    Hold,
    /// Run the law on the observers' prediction and publish its command (DEGRADED).
    Predict,
    /// Publish this command (SAFE: on the ramp or at the safe command).
    Command([f64; CHANNELS]),
}

/// SAFE's ramp: linear in time from `from` at `origin_ns` to `to` `safe_ramp_ns` later.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Ramp {
    origin_ns: u64,
    from: [f64; CHANNELS],
    to: [f64; CHANNELS],
}

/// The graded fail-safe of one run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FailSafe {
    settings: FailSafeSettings,
    mode: CommandMode,
    stale_in_a_row: u64,
    /// When DEGRADED began.
    degraded_since_ns: u64,
    ramp: Ramp,
}

impl FailSafe {
    pub fn new(settings: FailSafeSettings) -> Self {
        Self {
            settings,
            mode: CommandMode::Normal,
            stale_in_a_row: 0,
            degraded_since_ns: 0,
            ramp: Ramp {
                origin_ns: 0,
                from: [0.0; CHANNELS],
                to: [0.0; CHANNELS],
            },
        }
    }

    pub fn settings(&self) -> &FailSafeSettings {
        &self.settings
    }

    /// Sets the stale ticks before DEGRADED (the caller checks the range).
    pub fn set_stale_after_ticks(&mut self, ticks: u32) {
        self.settings.stale_after_ticks = ticks;
    }

    pub fn mode(&self) -> CommandMode {
        self.mode
    }

    /// Stale ticks in a row so far (0 after a fresh state).
    pub fn stale_in_a_row(&self) -> u64 {
        self.stale_in_a_row
    }

    /// A fresh state was answered: NORMAL again. Returns the mode it leaves.
    pub fn fresh(&mut self) -> CommandMode {
        self.stale_in_a_row = 0;
        std::mem::replace(&mut self.mode, CommandMode::Normal)
    }

    /// The command was not finite: SAFE at once, at zero force, no ramp.
    pub fn non_finite(&mut self) {
        self.mode = CommandMode::Safe;
        self.ramp = Ramp {
            origin_ns: 0,
            from: [0.0; CHANNELS],
            to: [0.0; CHANNELS],
        };
    }

    /// A tick at `now_ns` without a fresh state. `last_u` is the command published last (the
    /// ramp's start); `safe_command` gives the command SAFE ramps to, asked for once, when
    /// SAFE begins (a non-finite value there is taken as zero).
    pub fn stale(
        &mut self,
        now_ns: u64,
        last_u: &[f64; CHANNELS],
        safe_command: impl FnOnce() -> [f64; CHANNELS],
    ) -> Stale {
        self.stale_in_a_row += 1;
        let s = self.settings;
        match self.mode {
            CommandMode::Normal if self.stale_in_a_row < u64::from(s.stale_after_ticks) => {
                return Stale::Hold;
            }
            CommandMode::Normal if s.degraded_max_ns > 0 => {
                self.mode = CommandMode::Degraded;
                self.degraded_since_ns = now_ns;
                return Stale::Predict;
            }
            CommandMode::Normal => self.begin_safe(now_ns, last_u, safe_command),
            CommandMode::Degraded
                if now_ns.saturating_sub(self.degraded_since_ns) < s.degraded_max_ns =>
            {
                return Stale::Predict;
            }
            // The ramp starts when DEGRADED ran out, not at the tick that noticed: a stall of
            // the controller itself does not stretch it.
            CommandMode::Degraded => {
                let ran_out_ns = self.degraded_since_ns + s.degraded_max_ns;
                self.begin_safe(ran_out_ns.min(now_ns), last_u, safe_command);
            }
            CommandMode::Safe => {}
        }
        Stale::Command(self.ramp_at(now_ns))
    }

    /// The law's prediction gave no command: SAFE from `now_ns`, as if DEGRADED had run out.
    pub fn prediction_failed(
        &mut self,
        now_ns: u64,
        last_u: &[f64; CHANNELS],
        safe_command: impl FnOnce() -> [f64; CHANNELS],
    ) -> [f64; CHANNELS] {
        self.begin_safe(now_ns, last_u, safe_command);
        self.ramp_at(now_ns)
    }

    fn begin_safe(
        &mut self,
        now_ns: u64,
        last_u: &[f64; CHANNELS],
        safe_command: impl FnOnce() -> [f64; CHANNELS],
    ) {
        let finite_or_zero = |u: [f64; CHANNELS]| u.map(|v| if v.is_finite() { v } else { 0.0 });
        self.mode = CommandMode::Safe;
        self.ramp = Ramp {
            origin_ns: now_ns,
            from: finite_or_zero(*last_u),
            to: finite_or_zero(safe_command()),
        };
    }

    /// The ramp's command at `now_ns`: `from + (to - from) * (now - origin) / safe_ramp`,
    /// exactly `to` from the ramp's end on.
    fn ramp_at(&self, now_ns: u64) -> [f64; CHANNELS] {
        let Ramp {
            origin_ns,
            from,
            to,
        } = self.ramp;
        let elapsed_ns = now_ns.saturating_sub(origin_ns);
        if elapsed_ns >= self.settings.safe_ramp_ns {
            return to;
        }
        let fraction = elapsed_ns as f64 / self.settings.safe_ramp_ns as f64;
        std::array::from_fn(|i| from[i] + (to[i] - from[i]) * fraction)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;
    const STALE_AFTER: u32 = 3;
    const DEGRADED_MS: u64 = 5;
    const RAMP_MS: u64 = 4;
    const LAST: [f64; CHANNELS] = [8.0, -8.0, 4.0, 0.0, 1.0, 2.0, 16.0, -4.0, 8.0];
    const HOLD: [f64; CHANNELS] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 4.0, 4.0, -8.0];

    fn fail_safe(degraded_ms: u64, ramp_ms: u64) -> FailSafe {
        FailSafe::new(FailSafeSettings {
            stale_after_ticks: STALE_AFTER,
            degraded_max_ns: degraded_ms * MS,
            safe_ramp_ns: ramp_ms * MS,
        })
    }

    /// The stale ticks at 1 ms, from `from_ms` to `to_ms` (both included).
    fn run(f: &mut FailSafe, from_ms: u64, to_ms: u64) -> Vec<Stale> {
        (from_ms..=to_ms)
            .map(|t| f.stale(t * MS, &LAST, || HOLD))
            .collect()
    }

    #[test]
    fn the_first_stale_ticks_publish_nothing_so_the_plant_holds_the_last_command() {
        let mut f = fail_safe(DEGRADED_MS, RAMP_MS);
        let ticks = run(&mut f, 1, u64::from(STALE_AFTER) - 1);
        assert!(ticks.iter().all(|s| *s == Stale::Hold), "{ticks:?}");
        assert_eq!(f.mode(), CommandMode::Normal);
    }

    #[test]
    fn normal_goes_degraded_on_the_stale_after_ticks_th_stale_tick() {
        let mut f = fail_safe(DEGRADED_MS, RAMP_MS);
        run(&mut f, 1, u64::from(STALE_AFTER) - 1);
        assert_eq!(f.stale(3 * MS, &LAST, || HOLD), Stale::Predict);
        assert_eq!(f.mode(), CommandMode::Degraded);
    }

    #[test]
    fn degraded_predicts_for_degraded_max_ms_then_safe_ramps_to_the_safe_command() {
        let mut f = fail_safe(DEGRADED_MS, RAMP_MS);
        run(&mut f, 1, 2);
        // DEGRADED from 3 ms: ticks 3..=7 predict (5 ms), SAFE from 8 ms.
        let degraded = run(&mut f, 3, 7);
        assert!(
            degraded.iter().all(|s| *s == Stale::Predict),
            "{degraded:?}"
        );
        let ramp: Vec<_> = run(&mut f, 8, 14)
            .into_iter()
            .map(|s| match s {
                Stale::Command(u) => u,
                other => panic!("SAFE publishes a command, not {other:?}"),
            })
            .collect();
        assert_eq!(f.mode(), CommandMode::Safe);
        // Exact per tick: from LAST at 8 ms to HOLD at 12 ms in quarters, then HOLD.
        let expected = |k: f64| -> [f64; CHANNELS] {
            std::array::from_fn(|i| LAST[i] + (HOLD[i] - LAST[i]) * (k / 4.0))
        };
        assert_eq!(ramp[0], LAST);
        assert_eq!(ramp[1], expected(1.0));
        assert_eq!(ramp[1][0], 6.0);
        assert_eq!(ramp[2][6], 10.0);
        assert_eq!(ramp[3], expected(3.0));
        assert_eq!(ramp[4], HOLD);
        assert_eq!(ramp[5], HOLD);
        assert_eq!(ramp[6], HOLD);
    }

    #[test]
    fn a_late_tick_at_the_end_of_degraded_finds_the_ramp_already_under_way() {
        let mut f = fail_safe(DEGRADED_MS, RAMP_MS);
        run(&mut f, 1, 7);
        // DEGRADED ran out at 8 ms; the loop stalled until 10 ms: half way down the ramp.
        let Stale::Command(u) = f.stale(10 * MS, &LAST, || HOLD) else {
            panic!("SAFE publishes a command");
        };
        assert_eq!(u[6], 10.0);
    }

    #[test]
    fn the_ramp_follows_the_clock_not_the_tick_count() {
        let mut f = fail_safe(0, RAMP_MS);
        run(&mut f, 1, 2);
        assert_eq!(f.stale(3 * MS, &LAST, || HOLD), Stale::Command(LAST));
        // The loop stalled: the next tick comes 2 ms later, half way along the ramp.
        let Stale::Command(u) = f.stale(5 * MS, &LAST, || HOLD) else {
            panic!("SAFE publishes a command");
        };
        assert_eq!(u[6], 10.0);
    }

    #[test]
    fn degraded_max_ms_zero_goes_safe_at_once_and_a_zero_ramp_steps() {
        let mut f = fail_safe(0, 0);
        run(&mut f, 1, 2);
        assert_eq!(f.stale(3 * MS, &LAST, || HOLD), Stale::Command(HOLD));
        assert_eq!(f.mode(), CommandMode::Safe);
    }

    #[test]
    fn the_safe_command_is_asked_for_once_when_safe_begins() {
        let mut f = fail_safe(1, RAMP_MS);
        let mut asked = 0;
        for t in 1..20 {
            f.stale(t * MS, &LAST, || {
                asked += 1;
                HOLD
            });
        }
        assert_eq!(asked, 1);
    }

    #[test]
    fn a_fresh_state_returns_to_normal_from_degraded_and_from_safe() {
        let mut f = fail_safe(DEGRADED_MS, RAMP_MS);
        run(&mut f, 1, 4);
        assert_eq!(f.fresh(), CommandMode::Degraded);
        assert_eq!(f.mode(), CommandMode::Normal);
        assert_eq!(f.stale_in_a_row(), 0);
        // The count starts again: stale_after_ticks more before DEGRADED.
        assert_eq!(f.stale(10 * MS, &LAST, || HOLD), Stale::Hold);
        run(&mut f, 11, 30);
        assert_eq!(f.mode(), CommandMode::Safe);
        assert_eq!(f.fresh(), CommandMode::Safe);
        assert_eq!(f.mode(), CommandMode::Normal);
    }

    #[test]
    fn a_second_episode_gets_a_whole_degraded_stretch_and_ramp() {
        let mut f = fail_safe(DEGRADED_MS, RAMP_MS);
        run(&mut f, 1, 30);
        f.fresh();
        run(&mut f, 101, 102);
        let degraded = run(&mut f, 103, 107);
        assert!(
            degraded.iter().all(|s| *s == Stale::Predict),
            "{degraded:?}"
        );
        assert_eq!(f.stale(108 * MS, &LAST, || HOLD), Stale::Command(LAST));
    }

    #[test]
    fn a_non_finite_command_is_safe_at_once_at_zero_force() {
        let mut f = fail_safe(DEGRADED_MS, RAMP_MS);
        f.non_finite();
        assert_eq!(f.mode(), CommandMode::Safe);
        assert_eq!(
            f.stale(2 * MS, &LAST, || HOLD),
            Stale::Command([0.0; CHANNELS])
        );
    }

    #[test]
    fn a_non_finite_start_or_safe_command_ramps_from_or_to_zero_on_that_channel() {
        let mut f = fail_safe(0, 0);
        let mut last = LAST;
        last[2] = f64::NAN;
        run(&mut f, 1, 2);
        let mut hold = HOLD;
        hold[6] = f64::INFINITY;
        let Stale::Command(u) = f.stale(3 * MS, &last, || hold) else {
            panic!("SAFE publishes a command");
        };
        assert!(u.iter().all(|v| v.is_finite()), "{u:?}");
        assert_eq!(u[6], 0.0);
    }

    #[test]
    fn a_failed_prediction_goes_safe_from_the_last_command() {
        let mut f = fail_safe(DEGRADED_MS, RAMP_MS);
        run(&mut f, 1, 3);
        assert_eq!(f.prediction_failed(3 * MS, &LAST, || HOLD), LAST);
        assert_eq!(f.mode(), CommandMode::Safe);
    }
}
