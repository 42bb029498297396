//! What every [`Plant`] must do, written once and run against each implementation: the
//! simulator, the simulator inside a [`FaultyPlant`](crate::inject::FaultyPlant) with no
//! faults, and the loopback stub (`plant/tests/conformance.rs`). A hardware bridge runs the
//! same checks against its own test double with [`conformance_tests!`](crate::conformance_tests).
//!
//! Each check builds fresh plants with `make` and panics with what differs, as a test does.
//! The plants `make` builds must start in `initial`, have a finite run of at least
//! [`MIN_RUN_PERIODS`] periods (short runs keep the checks fast), and actuator limits of at
//! least [`SMALL_COMMAND`] on every channel.

use ipc_types::CHANNELS;

use crate::plant::{Plant, PlantError, PlantReading};

/// The shortest run the checks need, periods.
pub const MIN_RUN_PERIODS: u64 = 20;
/// Largest magnitude of the commands the checks expect a plant to apply unclamped, N and N m.
pub const SMALL_COMMAND: f64 = 1.0;
/// A command far beyond any actuator, N and N m.
pub const HUGE_COMMAND: f64 = 1e9;

/// The state a plant starts in: `q` (m, rad) and `q'` (m/s, rad/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InitialState {
    pub q: [f64; CHANNELS],
    pub qd: [f64; CHANNELS],
}

/// A command within [`SMALL_COMMAND`] on every channel, different per channel and in sign, so
/// that a channel mix-up shows.
pub fn small_command() -> [f64; CHANNELS] {
    std::array::from_fn(|i| {
        let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
        sign * SMALL_COMMAND * (i + 1) as f64 / CHANNELS as f64
    })
}

fn read<P: Plant>(plant: &mut P) -> PlantReading {
    plant.read().unwrap_or_else(|e| panic!("read refused: {e}"))
}

fn write<P: Plant>(plant: &mut P, u: &[f64; CHANNELS]) {
    plant
        .write(u)
        .unwrap_or_else(|e| panic!("write of {u:?} refused: {e}"));
}

fn advance<P: Plant>(plant: &mut P) {
    plant
        .advance()
        .unwrap_or_else(|e| panic!("advance refused: {e}"));
}

fn run_periods<P: Plant>(plant: &P) -> u64 {
    let periods = plant
        .run_periods()
        .expect("the conformance checks need a plant with a finite run");
    assert!(
        periods >= MIN_RUN_PERIODS,
        "the run has {periods} periods; the checks need {MIN_RUN_PERIODS}"
    );
    periods
}

/// Bit-exact equality of two readings (NaN, the "not known" of the simulation-only fields,
/// equals itself).
fn assert_same_reading(a: &PlantReading, b: &PlantReading, what: &str) {
    let bits = |v: &[f64; CHANNELS]| v.map(f64::to_bits);
    let fields = |r: &PlantReading| {
        (
            r.time_ns,
            bits(&r.q),
            bits(&r.qd),
            bits(&r.qdd_true),
            bits(&r.disturbance_true),
            bits(&r.u_applied),
            r.payload_attached,
            r.fault_injected,
        )
    };
    assert_eq!(fields(a), fields(b), "{what}:\n{a:?}\n{b:?}");
}

/// `q`, `q'` and `u_applied` finite; the simulation-only fields finite or NaN ("not known"),
/// never infinite.
fn assert_plausible(r: &PlantReading, what: &str) {
    for (name, values) in [("q", &r.q), ("qd", &r.qd), ("u_applied", &r.u_applied)] {
        assert!(
            values.iter().all(|v| v.is_finite()),
            "{what}: {name} {values:?}"
        );
    }
    for (name, values) in [
        ("qdd_true", &r.qdd_true),
        ("disturbance_true", &r.disturbance_true),
    ] {
        assert!(
            values.iter().all(|v| !v.is_infinite()),
            "{what}: {name} {values:?}"
        );
    }
}

/// Before any advance the plant reports its initial state at time 0, with no force applied.
pub fn the_first_reading_is_the_initial_state<P: Plant>(
    make: impl Fn() -> P,
    initial: &InitialState,
) {
    let mut plant = make();
    let r = read(&mut plant);
    assert_eq!(r.time_ns, 0, "time");
    assert_eq!(r.q, initial.q, "q");
    assert_eq!(r.qd, initial.qd, "qd");
    assert_eq!(r.u_applied, [0.0; CHANNELS], "u_applied");
    assert!(!r.fault_injected, "fault_injected");
    assert_plausible(&r, "first reading");
}

/// Reads and writes do not move the plant: only an advance does.
pub fn reading_and_writing_do_not_move_the_plant<P: Plant>(make: impl Fn() -> P) {
    let mut plant = make();
    let before = read(&mut plant);
    assert_same_reading(&before, &read(&mut plant), "a second read");
    write(&mut plant, &small_command());
    assert_same_reading(&before, &read(&mut plant), "a read after a write");
}

/// The period is positive, and after `k` advances the plant's time is `k * period` exactly.
pub fn time_is_k_periods_after_k_advances<P: Plant>(make: impl Fn() -> P) {
    let mut plant = make();
    let period_ns = plant.period_ns();
    assert!(period_ns > 0, "period");
    for k in 1..=MIN_RUN_PERIODS {
        advance(&mut plant);
        assert_eq!(
            read(&mut plant).time_ns,
            k * period_ns,
            "after {k} advances"
        );
        assert_eq!(plant.period_ns(), period_ns, "the period changed");
    }
}

/// A command within the limits is applied as written, from the next advance on.
pub fn u_applied_is_the_command_within_the_limits<P: Plant>(make: impl Fn() -> P) {
    let mut plant = make();
    let u = small_command();
    write(&mut plant, &u);
    advance(&mut plant);
    assert_eq!(read(&mut plant).u_applied, u);
}

/// Before any write the plant advances with zero force; a command is held over every advance
/// until the next write (zero-order hold).
pub fn the_command_is_held_until_the_next_write<P: Plant>(make: impl Fn() -> P) {
    let mut plant = make();
    advance(&mut plant);
    assert_eq!(
        read(&mut plant).u_applied,
        [0.0; CHANNELS],
        "before any write"
    );
    let u = small_command();
    write(&mut plant, &u);
    for k in 1..=3 {
        advance(&mut plant);
        assert_eq!(
            read(&mut plant).u_applied,
            u,
            "{k} advances after the write"
        );
    }
    let next = u.map(|v| -v);
    write(&mut plant, &next);
    advance(&mut plant);
    assert_eq!(read(&mut plant).u_applied, next, "after the next write");
}

/// A command beyond the actuators is clamped to a fixed limit per channel: finite, of the
/// command's sign, and the same however far beyond it the command goes.
pub fn a_command_beyond_the_limits_is_clamped_to_a_fixed_limit<P: Plant>(make: impl Fn() -> P) {
    let applied = |scale: f64| {
        let mut plant = make();
        let u: [f64; CHANNELS] = small_command().map(|v| v.signum() * HUGE_COMMAND * scale);
        write(&mut plant, &u);
        advance(&mut plant);
        (u, read(&mut plant).u_applied)
    };
    let (u, once) = applied(1.0);
    let (_, twice) = applied(2.0);
    for i in 0..CHANNELS {
        assert!(once[i].is_finite(), "channel {i}: {}", once[i]);
        assert_eq!(once[i].signum(), u[i].signum(), "channel {i}: sign");
        assert!(once[i].abs() < HUGE_COMMAND, "channel {i}: not clamped");
        assert!(
            once[i].abs() >= SMALL_COMMAND,
            "channel {i}: limit below SMALL_COMMAND"
        );
        assert_eq!(once[i], twice[i], "channel {i}: the limit moved");
    }
}

/// A non-finite command is refused, naming its channel, and the command held before stays.
pub fn a_non_finite_command_is_refused_and_the_held_command_stays<P: Plant>(make: impl Fn() -> P) {
    const BAD_CHANNEL: usize = 4;
    let mut plant = make();
    let u = small_command();
    write(&mut plant, &u);
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut command = u;
        command[BAD_CHANNEL] = bad;
        assert_eq!(
            plant.write(&command),
            Err(PlantError::NonFiniteCommand {
                channel: BAD_CHANNEL
            }),
            "{bad}"
        );
    }
    advance(&mut plant);
    assert_eq!(read(&mut plant).u_applied, u);
}

/// Over a whole run of bounded, changing commands every reading is plausible (finite state and
/// force) and no fault is reported.
pub fn readings_stay_finite_over_a_run<P: Plant>(make: impl Fn() -> P) {
    let mut plant = make();
    let periods = run_periods(&plant);
    let base = small_command();
    for k in 0..periods {
        let phase = k as f64 * 0.1;
        write(&mut plant, &base.map(|v| v * phase.sin()));
        advance(&mut plant);
        let r = read(&mut plant);
        assert_plausible(&r, &format!("after {} advances", k + 1));
        assert!(!r.fault_injected, "after {} advances", k + 1);
    }
}

/// A run of `N` periods takes exactly `N` advances: the next is refused and the plant stays at
/// its last state.
pub fn the_run_length_is_respected<P: Plant>(make: impl Fn() -> P) {
    let mut plant = make();
    let periods = run_periods(&plant);
    for _ in 0..periods {
        advance(&mut plant);
    }
    let last = read(&mut plant);
    assert_eq!(last.time_ns, periods * plant.period_ns(), "time at the end");
    assert_eq!(
        plant.advance(),
        Err(PlantError::RunEnded { periods }),
        "an advance past the end"
    );
    assert_same_reading(&last, &read(&mut plant), "after the refused advance");
}

/// Every check of this module as `#[test]`s in a module `$name`, for plants built by `$make`
/// (a closure) starting in `$initial` (an [`InitialState`]).
#[macro_export]
macro_rules! conformance_tests {
    ($name:ident, $make:expr, $initial:expr) => {
        mod $name {
            #[allow(unused_imports)]
            use super::*;
            use $crate::conformance as c;

            #[test]
            fn the_first_reading_is_the_initial_state() {
                c::the_first_reading_is_the_initial_state($make, &$initial);
            }

            #[test]
            fn reading_and_writing_do_not_move_the_plant() {
                c::reading_and_writing_do_not_move_the_plant($make);
            }

            #[test]
            fn time_is_k_periods_after_k_advances() {
                c::time_is_k_periods_after_k_advances($make);
            }

            #[test]
            fn u_applied_is_the_command_within_the_limits() {
                c::u_applied_is_the_command_within_the_limits($make);
            }

            #[test]
            fn the_command_is_held_until_the_next_write() {
                c::the_command_is_held_until_the_next_write($make);
            }

            #[test]
            fn a_command_beyond_the_limits_is_clamped_to_a_fixed_limit() {
                c::a_command_beyond_the_limits_is_clamped_to_a_fixed_limit($make);
            }

            #[test]
            fn a_non_finite_command_is_refused_and_the_held_command_stays() {
                c::a_non_finite_command_is_refused_and_the_held_command_stays($make);
            }

            #[test]
            fn readings_stay_finite_over_a_run() {
                c::readings_stay_finite_over_a_run($make);
            }

            #[test]
            fn the_run_length_is_respected() {
                c::the_run_length_is_respected($make);
            }
        }
    };
}
