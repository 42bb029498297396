//! The real binaries survive each other's crashes and the plant's injected faults: the
//! controller's fail-safe acts (DEGRADED, then SAFE) within `stale_after_ticks` + 1 ticks and
//! it comes back bumplessly, the plant holds the controller's command for `hold_last_ms` and then ramps it
//! out, and no command the controller publishes is ever non-finite.

use std::time::{Duration, Instant};

use auvms_tests::{watch_states, ChildGuard, Deployment, PeerWatcher, TelemetryRecorder};
use ipc_types::{CommandMode, StateFlags, Telemetry};

/// The controller's default `thresholds.stale_after_ticks`.
const STALE_AFTER_TICKS: u64 = 3;
/// The plant's default `hold_last_ms`, ns.
const HOLD_LAST_NS: u64 = 100_000_000;
const PLANT_PERIOD_NS: u64 = 1_000_000;
/// Normal ticks that show a run is served before the next fault.
const SERVED_TICKS: usize = 300;
/// A fresh run begins at the new plant's first states...
const FRESH_RUN_FIRST_STATES: u64 = 10;
/// ...with the observers started from the measurement (m, rad), not from the estimates the
/// previous run left.
const BUMPLESS_START: f64 = 1e-3;
const PLANT_RESTARTS: u64 = 5;
const WITHIN: Duration = Duration::from_secs(5);

/// The fail-safe acts: DEGRADED or SAFE.
fn fail_safe_acts(t: &Telemetry) -> bool {
    t.mode != CommandMode::Normal as u32
}

/// The telemetry of run `run_id` in `samples`.
fn of_run(samples: &[Telemetry], run_id: u64) -> impl Iterator<Item = &Telemetry> {
    samples.iter().filter(move |t| t.header.run_id == run_id)
}

fn normal_ticks(samples: &[Telemetry], run_id: u64) -> usize {
    of_run(samples, run_id)
        .filter(|t| !fail_safe_acts(t))
        .count()
}

fn every_command_is_finite(samples: &[Telemetry]) {
    for t in samples {
        assert!(
            t.u.iter().all(|u| u.is_finite()),
            "run {} tick {} published a non-finite command {:?}",
            t.header.run_id,
            t.header.seq,
            t.u
        );
    }
}

/// Ticks from the last fresh state used (after `from_tick`) to the first SAFE command.
fn ticks_to_safe(samples: &[Telemetry], run_id: u64, from_tick: u64) -> u64 {
    let run: Vec<&Telemetry> = of_run(samples, run_id)
        .filter(|t| t.header.seq >= from_tick)
        .collect();
    let first_safe = run
        .iter()
        .position(|t| fail_safe_acts(t))
        .unwrap_or_else(|| panic!("run {run_id} never went SAFE"));
    assert!(first_safe > 0, "run {run_id} was SAFE from the start");
    // Stale ticks repeat the sequence number of the last state used.
    let last_state = run[first_safe - 1].state_seq;
    let last_fresh = run[..first_safe]
        .iter()
        .find(|t| t.state_seq == last_state)
        .expect("the last state used is in the record");
    run[first_safe].header.seq - last_fresh.header.seq
}

/// The run's first tick answers one of the plant's first states with observers re-initialised
/// from that state (bumpless), and the run then serves fresh states.
fn assert_fresh_start(samples: &[Telemetry], run_id: u64) {
    let first = of_run(samples, run_id)
        .next()
        .expect("the run has telemetry");
    assert!(
        first.state_seq < FRESH_RUN_FIRST_STATES,
        "run {run_id} began at state {}",
        first.state_seq
    );
    for i in 0..ipc_types::CHANNELS {
        let gap = (first.z1[i] - first.q[i]).abs();
        assert!(
            gap < BUMPLESS_START,
            "run {run_id}: observer {i} started {gap} away from the measurement"
        );
    }
}

#[test]
fn a_killed_plant_makes_the_controller_safe_and_each_new_plant_gets_a_fresh_run() {
    let _machine = auvms_tests::machine_alone();
    let d = Deployment::new("plant-killed");
    let mut controller = d.controller("controller.log");
    let mut telemetry = TelemetryRecorder::new(&d.prefix);
    for restart in 0..PLANT_RESTARTS {
        let run_id = 7_000 + restart;
        let mut plant = d.plant(&format!("plant-{run_id}.log"), run_id, &[]);
        telemetry.record_until(WITHIN, |s| normal_ticks(s, run_id) >= SERVED_TICKS);
        assert!(
            normal_ticks(&telemetry.samples, run_id) >= SERVED_TICKS,
            "run {run_id} not served:\n{}\n{}",
            plant.stderr(),
            controller.stderr()
        );
        assert_fresh_start(&telemetry.samples, run_id);
        let last_normal_tick = of_run(&telemetry.samples, run_id)
            .map(|t| t.header.seq)
            .max()
            .unwrap();

        plant.kill_hard();
        // A SAFE tick may already stand at the run's start (the controller was SAFE when the
        // new plant appeared); wait for one after the kill.
        telemetry.record_until(WITHIN, |s| {
            of_run(s, run_id).any(|t| t.header.seq > last_normal_tick && fail_safe_acts(t))
        });
        let ticks = ticks_to_safe(
            &telemetry.samples,
            run_id,
            last_normal_tick.saturating_sub(50),
        );
        assert!(
            ticks <= STALE_AFTER_TICKS + 1,
            "run {run_id}: SAFE {ticks} ticks after the last normal command"
        );
        assert!(controller.is_running(), "{}", controller.stderr());
    }
    every_command_is_finite(&telemetry.samples);
    assert!(controller.is_running(), "{}", controller.stderr());
}

fn applies_a_command(s: &ipc_types::PlantState) -> bool {
    !StateFlags(s.flags).contains(StateFlags::COMMAND_TIMEOUT)
        && s.u_applied.iter().any(|&u| u != 0.0)
}

#[test]
fn a_killed_controller_makes_the_plant_apply_zero_force_and_a_new_controller_takes_over() {
    let _machine = auvms_tests::machine_alone();
    let d = Deployment::new("controller-killed");
    let mut first = d.controller("controller-1.log");
    let mut plant = d.plant("plant.log", 8_001, &[]);
    let watcher = PeerWatcher::new(&d.prefix);

    let mut served = 0;
    watch_states(
        &watcher,
        WITHIN,
        |_| {},
        |s| {
            served += usize::from(applies_a_command(s));
            served >= SERVED_TICKS / 10
        },
    );
    first.kill_hard();

    // Every state the plant publishes holds a command at most hold_last old, or is flagged
    // (the command ramping out).
    let mut previous: Option<ipc_types::PlantState> = None;
    let mut follows_seen = false;
    let timed_out = watch_states(
        &watcher,
        WITHIN,
        |s| {
            let flagged = StateFlags(s.flags).contains(StateFlags::COMMAND_TIMEOUT);
            if !flagged {
                assert!(
                    s.last_command_age_ns <= HOLD_LAST_NS,
                    "seq {} applied a command {} ns old",
                    s.header.seq,
                    s.last_command_age_ns
                );
            }
        },
        |s| {
            let flagged = StateFlags(s.flags).contains(StateFlags::COMMAND_TIMEOUT);
            let seen_before = previous.replace(*s);
            // Whether the state before this one was seen too: then a flagged state is the
            // first one flagged.
            follows_seen = seen_before.is_some_and(|p| p.header.seq + 1 == s.header.seq);
            flagged
        },
    );
    // The first state applying zero force came at the plant tick after the timeout (its age
    // is only known when the watcher saw the state before it).
    if follows_seen {
        assert!(
            timed_out.last_command_age_ns <= HOLD_LAST_NS + PLANT_PERIOD_NS,
            "the ramp began only once the command was {} ns old",
            timed_out.last_command_age_ns
        );
    }
    assert!(plant.is_running(), "{}", plant.stderr());
    plant.wait_for_log("controller lost, ramping to zero force", WITHIN);

    let _second = d.controller("controller-2.log");
    watch_states(&watcher, WITHIN, |_| {}, applies_a_command);
    assert!(plant.is_running(), "{}", plant.stderr());
    plant.wait_for_log("controller back", WITHIN);
}

#[test]
fn both_killed_and_both_restarted_serve_a_fresh_run() {
    let _machine = auvms_tests::machine_alone();
    let d = Deployment::new("both-killed");
    for (round, run_id) in [(1, 9_001_u64), (2, 9_002)] {
        let mut controller = d.controller(&format!("controller-{round}.log"));
        let mut telemetry = TelemetryRecorder::new(&d.prefix);
        let mut plant = d.plant(&format!("plant-{round}.log"), run_id, &[]);
        telemetry.record_until(WITHIN, |s| normal_ticks(s, run_id) >= SERVED_TICKS);
        assert!(
            normal_ticks(&telemetry.samples, run_id) >= SERVED_TICKS,
            "round {round}:\n{}\n{}",
            plant.stderr(),
            controller.stderr()
        );
        assert_fresh_start(&telemetry.samples, run_id);
        every_command_is_finite(&telemetry.samples);
        plant.kill_hard();
        controller.kill_hard();
    }
}

/// Runs a plant with `fault` (from `FAULT_AT_S` on) against a fresh controller; the telemetry
/// of the run, from the fault on, once the controller has served the run again after it.
fn run_with_fault(
    test: &str,
    run_id: u64,
    fault: &str,
) -> (Vec<Telemetry>, ChildGuard, Deployment) {
    let d = Deployment::new(test);
    let controller = d.controller("controller.log");
    let mut telemetry = TelemetryRecorder::new(&d.prefix);
    let watcher = PeerWatcher::new(&d.prefix);
    let _plant = d.plant("plant.log", run_id, &["--inject", fault]);
    let start = Instant::now();
    // Past the fault, and served again for a while.
    let mut recovered = false;
    while start.elapsed() < WITHIN && !recovered {
        telemetry.drain();
        if let Some(command) = watcher.command() {
            assert!(command.u.iter().all(|u| u.is_finite()), "{command:?}");
        }
        // The host's own stalls may engage the fail-safe before the fault: look from the fault on.
        let s: Vec<Telemetry> = telemetry
            .samples
            .iter()
            .filter(|t| t.sim_time_ns >= FAULT_AT_NS)
            .copied()
            .collect();
        let first_safe = s.iter().position(fail_safe_acts);
        recovered = first_safe
            .is_some_and(|i| s[i..].iter().filter(|t| !fail_safe_acts(t)).count() >= SERVED_TICKS);
        std::thread::sleep(Duration::from_micros(200));
    }
    let from_fault = telemetry
        .samples
        .into_iter()
        .filter(|t| t.sim_time_ns >= FAULT_AT_NS)
        .collect();
    (from_fault, controller, d)
}

/// A little before the injected faults begin (`@0.5`), ns of run time: the ticks without a
/// fresh state repeat the simulated time of the last state answered, just before the fault.
const FAULT_AT_NS: u64 = 490_000_000;

#[test]
fn injected_nan_states_are_refused_the_controller_goes_safe_and_recovers() {
    let _machine = auvms_tests::machine_alone();
    const RUN: u64 = 9_101;
    let (samples, mut controller, _d) = run_with_fault("inject-nan", RUN, "nan@0.5:0.02");
    every_command_is_finite(&samples);
    let first_safe = samples.iter().position(fail_safe_acts).unwrap_or_else(|| {
        panic!("never SAFE:\n{}", controller.stderr());
    });
    let after = samples[first_safe..]
        .iter()
        .filter(|t| !fail_safe_acts(t))
        .count();
    assert!(
        after >= SERVED_TICKS,
        "no recovery:\n{}",
        controller.stderr()
    );
    assert!(samples.iter().all(|t| t.header.run_id == RUN));
    assert!(controller.is_running());
    controller.wait_for_log("states refused (q[0] is not finite)", WITHIN);
}

#[test]
fn a_frozen_plant_makes_the_controller_safe_and_the_resumed_plant_is_served_again() {
    let _machine = auvms_tests::machine_alone();
    const RUN: u64 = 9_201;
    let (samples, mut controller, _d) = run_with_fault("inject-freeze", RUN, "freeze@0.5:0.2");
    every_command_is_finite(&samples);
    let first_safe = samples.iter().position(fail_safe_acts).unwrap_or_else(|| {
        panic!("never SAFE:\n{}", controller.stderr());
    });
    let ticks = ticks_to_safe(&samples, RUN, samples[0].header.seq);
    assert!(
        ticks <= STALE_AFTER_TICKS + 1,
        "SAFE {ticks} ticks after the last command"
    );
    let after = samples[first_safe..]
        .iter()
        .filter(|t| !fail_safe_acts(t))
        .count();
    assert!(
        after >= SERVED_TICKS,
        "no recovery: {} samples from the fault on, the first fail-safe one at {first_safe}, {after} normal after it:\n{}",
        samples.len(),
        controller.stderr()
    );
    controller.wait_for_log("leaving SAFE", WITHIN);
}

#[test]
fn sigterm_publishes_safe_writes_the_run_files_and_exits_0() {
    let _machine = auvms_tests::machine_alone();
    const RUN: u64 = 9_301;
    let d = Deployment::new("sigterm");
    let mut controller = d.controller("controller.log");
    let mut plant = d.plant("plant.log", RUN, &[]);
    let watcher = PeerWatcher::new(&d.prefix);
    let mut telemetry = TelemetryRecorder::new(&d.prefix);
    telemetry.record_until(WITHIN, |s| normal_ticks(s, RUN) >= SERVED_TICKS);

    controller.signal(libc::SIGTERM);
    let status = controller.wait_exit(WITHIN);
    assert_eq!(status.code(), Some(0), "{}", controller.stderr());
    let mut last = None;
    while let Some(c) = watcher.command() {
        last = Some(c);
    }
    // The newest command is kept by the service (history 1): the SAFE one sent on the way out.
    let last = last.expect("a command after SIGTERM");
    assert_eq!(last.mode, CommandMode::Safe as u32);
    assert_eq!(last.u, [0.0; ipc_types::CHANNELS]);

    let run_dir = d.dir.path().join("timing").join(format!("run-{RUN}"));
    let timing = auvms_tests::read_timing_json(&run_dir);
    assert!(timing["ticks"].as_u64().unwrap() >= SERVED_TICKS as u64);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run_dir.join("summary.json")).unwrap())
            .expect("summary.json is JSON");
    assert_eq!(summary["end"], "Stopped");
    assert_eq!(summary["run_id"], RUN);

    plant.signal(libc::SIGTERM);
    assert_eq!(
        plant.wait_exit(WITHIN).code(),
        Some(0),
        "{}",
        plant.stderr()
    );
}

#[test]
fn a_plant_crashing_by_injection_leaves_the_controller_safe_and_running() {
    let _machine = auvms_tests::machine_alone();
    const RUN: u64 = 9_401;
    let d = Deployment::new("inject-exit");
    let mut controller = d.controller("controller.log");
    let mut telemetry = TelemetryRecorder::new(&d.prefix);
    let mut plant = d.plant("plant.log", RUN, &["--inject", "exit@0.4"]);
    let status = plant.wait_exit(WITHIN);
    assert_eq!(status.code(), Some(auvms_plant::inject::CRASH_EXIT_CODE));
    telemetry.record_until(WITHIN, |s| of_run(s, RUN).any(fail_safe_acts));
    let ticks = ticks_to_safe(&telemetry.samples, RUN, 0);
    assert!(
        ticks <= STALE_AFTER_TICKS + 1,
        "SAFE {ticks} ticks after the last state"
    );
    every_command_is_finite(&telemetry.samples);
    assert!(controller.is_running(), "{}", controller.stderr());
}
