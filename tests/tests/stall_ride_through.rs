//! The graded fail-safes of both real binaries over real iceoryx2, with their shipped
//! defaults: a SIGKILLed controller leaves the plant at zero force within `hold_last_ms +
//! safe_ramp_ms` (plus one tick) of its last command; a SIGKILLed or SIGSTOPped plant puts the
//! controller at its safe command within `degraded_max_ms + safe_ramp_ms` (plus two ticks: each
//! transition is seen at the first tick after its time) of the `stale_after_ticks`-th stale
//! tick, DEGRADED's first; each time the next peer is served.
//!
//! Each test repeats its fault `AUVMS_STALL_REPEATS` times (default 3) and prints what each
//! round measured (`--nocapture`).

use std::time::Duration;

use auvms_tests::{watch_states, Deployment, PeerWatcher, TelemetryRecorder};
use ipc_types::{CommandMode, PlantState, StateFlags, Telemetry, CHANNELS};

const PERIOD_NS: u64 = 1_000_000;
/// The plant's default `hold_last_ms` and `safe_ramp_ms`, ns.
const PLANT_HOLD_NS: u64 = 100_000_000;
const PLANT_RAMP_NS: u64 = 100_000_000;
/// The controller's default `stale_after_ticks`, `degraded_max_ms` and `safe_ramp_ms`.
const STALE_AFTER_TICKS: u64 = 3;
const DEGRADED_MAX_NS: u64 = 100_000_000;
const SAFE_RAMP_NS: u64 = 100_000_000;
const SERVED: usize = 300;
/// Long enough for 20 rounds against one plant.
const PLANT_DURATION_S: u32 = 600;
const WITHIN: Duration = Duration::from_secs(5);

fn repeats() -> u64 {
    std::env::var("AUVMS_STALL_REPEATS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3)
}

fn applies_a_fresh_command(s: &PlantState) -> bool {
    !StateFlags(s.flags).contains(StateFlags::COMMAND_TIMEOUT)
        && s.u_applied.iter().any(|&u| u != 0.0)
}

#[test]
fn a_sigkilled_controller_leaves_the_plant_at_zero_force_within_hold_and_ramp_and_the_next_is_served(
) {
    let _machine = auvms_tests::machine_alone();
    let d = Deployment::with_plant_duration("stall-controller-killed", PLANT_DURATION_S);
    let mut plant = d.plant("plant.log", 26_001, &[]);
    let watcher = PeerWatcher::new(&d.prefix);
    let mut controller = d.controller("controller-0.log");
    // The bound on the age of a command still applied: the hold, the ramp and one tick.
    let zero_by_ns = PLANT_HOLD_NS + PLANT_RAMP_NS + PERIOD_NS;
    for round in 0..repeats() {
        let mut served = 0;
        watch_states(
            &watcher,
            WITHIN,
            |_| {},
            |s| {
                served += usize::from(applies_a_fresh_command(s));
                served >= SERVED / 10
            },
        );
        controller.kill_hard();
        let mut ramping = 0;
        let zero = watch_states(
            &watcher,
            WITHIN,
            |s| {
                let flagged = StateFlags(s.flags).contains(StateFlags::COMMAND_TIMEOUT);
                let age = s.last_command_age_ns;
                if !flagged {
                    assert!(
                        age < PLANT_HOLD_NS,
                        "round {round}: held a command {age} ns old"
                    );
                } else if s.u_applied.iter().any(|&u| u != 0.0) {
                    ramping += 1;
                    assert!(
                        age + PERIOD_NS <= zero_by_ns,
                        "round {round}: force {:?} from a command {age} ns old",
                        s.u_applied
                    );
                }
            },
            |s| {
                StateFlags(s.flags).contains(StateFlags::COMMAND_TIMEOUT)
                    && s.u_applied == [0.0; CHANNELS]
                    && s.last_command_age_ns != u64::MAX
            },
        );
        assert!(StateFlags(zero.flags).contains(StateFlags::COMMAND_TIMEOUT));
        assert!(
            ramping > 0,
            "round {round}: the plant stepped to zero instead of ramping"
        );
        eprintln!(
            "round {round}: plant at zero force, {ramping} ramping states seen, none from a command over {} ms old",
            (zero_by_ns - PERIOD_NS) / 1_000_000
        );
        assert!(plant.is_running(), "{}", plant.stderr());
        controller = d.controller(&format!("controller-{}.log", round + 1));
        watch_states(&watcher, WITHIN, |_| {}, applies_a_fresh_command);
    }
    assert!(plant.is_running(), "{}", plant.stderr());
    plant.wait_for_log("controller back", WITHIN);
}

/// Telemetry of run `run_id`.
fn of_run(samples: &[Telemetry], run_id: u64) -> Vec<Telemetry> {
    samples
        .iter()
        .filter(|t| t.header.run_id == run_id)
        .copied()
        .collect()
}

/// From the run's last tick answering a fresh state before `run`'s last SAFE stretch: when
/// DEGRADED began (the `stale_after_ticks`-th stale tick) and when the command reached the
/// safe command it then held, both as publish times; and the ramp's ticks.
fn fail_safe_times(run: &[Telemetry]) -> (u64, u64, usize) {
    let first_degraded = run
        .iter()
        .rposition(|t| t.mode == CommandMode::Normal as u32)
        .map(|i| i + 1)
        .expect("NORMAL ticks before the fault");
    let stale_from = run[first_degraded].header.seq;
    // Telemetry goes out every tick; a stale tick repeats the last state answered.
    let last_fresh = (1..first_degraded)
        .rev()
        .find(|&i| run[i].state_seq != run[i - 1].state_seq)
        .expect("fresh states before the fault");
    assert_eq!(
        stale_from - run[last_fresh].header.seq,
        STALE_AFTER_TICKS,
        "DEGRADED at the {STALE_AFTER_TICKS}rd stale tick"
    );
    assert_eq!(
        run[first_degraded].mode,
        CommandMode::Degraded as u32,
        "DEGRADED first, at tick {stale_from}"
    );
    let safe = &run[first_degraded..];
    let first_safe = safe
        .iter()
        .position(|t| t.mode == CommandMode::Safe as u32)
        .expect("SAFE after DEGRADED");
    assert!(safe[first_safe..]
        .iter()
        .all(|t| t.mode == CommandMode::Safe as u32));
    let held = safe.last().unwrap().u;
    let at_safe_command = safe
        .iter()
        .position(|t| t.mode == CommandMode::Safe as u32 && t.u == held)
        .unwrap();
    assert!(
        safe[at_safe_command..].iter().all(|t| t.u == held),
        "the safe command is held"
    );
    (
        safe[0].header.publish_time_ns,
        safe[at_safe_command].header.publish_time_ns,
        at_safe_command - first_safe,
    )
}

#[test]
fn a_sigkilled_or_sigstopped_plant_puts_the_controller_at_its_safe_command_within_degraded_and_ramp(
) {
    let _machine = auvms_tests::machine_alone();
    let d = Deployment::with_plant_duration("stall-plant-lost", PLANT_DURATION_S);
    let mut controller = d.controller("controller.log");
    let mut telemetry = TelemetryRecorder::new(&d.prefix);
    for round in 0..2 * repeats() {
        let run_id = 26_100 + round;
        let mut plant = d.plant(&format!("plant-{run_id}.log"), run_id, &[]);
        let normal = |s: &[Telemetry]| {
            s.iter()
                .filter(|t| t.header.run_id == run_id && t.mode == CommandMode::Normal as u32)
                .count()
        };
        telemetry.record_until(WITHIN, |s| normal(s) >= SERVED);
        assert!(
            normal(&telemetry.samples) >= SERVED,
            "run {run_id} not served:\n{}",
            controller.stderr()
        );
        let stop = round % 2 == 1;
        if stop {
            plant.signal(libc::SIGSTOP);
        } else {
            plant.kill_hard();
        }
        // Until the run has held its safe command for a while.
        telemetry.record_until(WITHIN, |s| {
            let run = of_run(s, run_id);
            run.len() > 2
                && run
                    .iter()
                    .rev()
                    .take(50)
                    .all(|t| t.mode == CommandMode::Safe as u32)
                && run
                    .iter()
                    .rev()
                    .take(50)
                    .all(|t| t.u == run[run.len() - 1].u)
        });
        let run = of_run(&telemetry.samples, run_id);
        let (degraded_ns, safe_ns, ramp_ticks) = fail_safe_times(&run);
        // The two transitions are seen at the first tick after their time: two ticks more.
        let within_ns = DEGRADED_MAX_NS + SAFE_RAMP_NS + 2 * PERIOD_NS;
        assert!(
            safe_ns - degraded_ns <= within_ns,
            "run {run_id} ({}): at the safe command {} ns after DEGRADED began",
            if stop { "SIGSTOP" } else { "SIGKILL" },
            safe_ns - degraded_ns
        );
        eprintln!(
            "run {run_id} ({}): at the safe command {:.3} ms after DEGRADED began, ramp of {ramp_ticks} ticks",
            if stop { "SIGSTOP" } else { "SIGKILL" },
            (safe_ns - degraded_ns) as f64 / 1e6
        );
        // A ramp, not a step (unless the last command was the safe one already).
        let before = run
            .iter()
            .rposition(|t| t.mode == CommandMode::Normal as u32)
            .unwrap();
        if run[before].u != run[run.len() - 1].u {
            assert!(
                ramp_ticks > 1,
                "run {run_id}: SAFE stepped in {ramp_ticks} ticks"
            );
        }
        assert!(
            run.iter().all(|t| t.u.iter().all(|u| u.is_finite())),
            "run {run_id}: a non-finite command"
        );
        if stop {
            plant.kill_hard();
        }
        assert!(controller.is_running(), "{}", controller.stderr());
    }
    // The next plant is served.
    let run_id = 26_199;
    let _plant = d.plant("plant-last.log", run_id, &[]);
    telemetry.record_until(WITHIN, |s| {
        s.iter()
            .filter(|t| t.header.run_id == run_id && t.mode == CommandMode::Normal as u32)
            .count()
            >= SERVED
    });
    assert!(
        of_run(&telemetry.samples, run_id).len() >= SERVED,
        "the next plant is served:\n{}",
        controller.stderr()
    );
}
