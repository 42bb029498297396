//! The real `auvms-controller` runs against the real `auvms-plant serve --plant loopback` in
//! lockstep over iceoryx2: the loop, the messages and the controller work against a plant
//! that is not the simulator, and the controller tracks Task I's reference on it.
//!
//! The bound. On the stub each channel is `y'' = b u + d` with `b` the controller's own `b0`
//! and `d` constant, so the FSMADRC law `u = (-k s + y_d'' - c e' - z3) / b0` leaves
//! `s' = -k s + eps` with `s = c e + e'` and `eps = d - z3` the observer's error. The observer
//! starts bumplessly at `z3 = 0` (no command before), so `eps(0) = d`, and with its triple pole
//! `eps` decays monotonically to 0 (never overshoots). Hence `|s| <= sup|eps| / k_min <= |d| /
//! k_min` and, from `e' = -c e + s` with `e(0) = 0` (Task I starts on its reference),
//! `|e| <= |d| / (k_min c)`: 5 mm for a load of 0.05 m/s^2 with `k_min = 1`, `c = 10`. What the
//! continuous argument leaves out (the 1 ms hold, the reference's jerk) is two orders below.
//! And since the stub is exactly the observer's model, the observer's disturbance estimate
//! `z3` ends at the load itself.
//!
//! The controller runs the paper's FSMADRC settings with `b0_mode = "fixed"`: the stub is a
//! decoupled double integrator with the controller's `b0`, not the vehicle-arm system the
//! nominal model of `"decoupled"` describes.

use std::time::Duration;

use auvms_plant::loopback::LOOPBACK_LOAD;
use auvms_tests::{binary, unique_prefix, ChildGuard, ScratchDir, TelemetryRecorder};
use ipc_types::{CommandMode, StateFlags};

/// Task I's first segment (to the pick-up at 5 s) and the start of the second, s.
const RUN_S: &str = "6";
const TICKS: usize = 6_001;
/// The fuzzy tuner's smallest `k` (docs/controllers.md) and the sliding surface slope `c`.
const K_MIN: f64 = 1.0;
const SURFACE_SLOPE: f64 = 10.0;
/// The last second, over which the observer must have found the load.
const SETTLED_TICKS: usize = 1_000;
/// `|z3 - d| / |d|` allowed there: the estimate is exact up to rounding.
const LOAD_ESTIMATE_TOLERANCE: f64 = 1e-3;

/// The paper's FSMADRC settings (docs/controllers.md) on the stub's own fixed gains.
const STUB_CONTROLLER: &str = "[controller]
kind = \"fsmadrc\"
b0_mode = \"fixed\"

[controller.fsmadrc]
c = [10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0]
e_max = [0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3]
e_dot_max = [3.0, 3.0, 3.0, 3.0, 3.0, 3.0, 3.0, 3.0, 3.0]
k_min = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
k_max = [15.0, 15.0, 15.0, 15.0, 15.0, 15.0, 15.0, 15.0, 15.0]
w_o_min = [400.0, 400.0, 400.0, 400.0, 400.0, 400.0, 400.0, 400.0, 400.0]
w_o_max = [1200.0, 1200.0, 1200.0, 1200.0, 1200.0, 1200.0, 1200.0, 1200.0, 1200.0]
";

#[test]
fn the_controller_tracks_task1_on_the_loopback_plant_within_the_load_bound() {
    let _machine = auvms_tests::machine_shared();
    let prefix = unique_prefix("loopback-lockstep");
    let dir = ScratchDir::new("loopback-lockstep");
    let out = dir.path().join("timing");
    let mut recorder = TelemetryRecorder::new(&prefix);
    let config = dir.path().join("controller.toml");
    std::fs::write(&config, STUB_CONTROLLER).unwrap();

    let mut controller = ChildGuard::spawn(
        &binary("auvms-controller"),
        &[
            "--config",
            config.to_str().unwrap(),
            "--mode",
            "lockstep",
            "--prefix",
            &prefix,
            "--scenario",
            "task1",
            "--runs",
            "1",
            "--output-dir",
            out.to_str().unwrap(),
        ],
        &dir.path().join("controller.log"),
    );
    controller.wait_for_log("serving lockstep", Duration::from_secs(10));
    let mut plant = ChildGuard::spawn(
        &binary("auvms-plant"),
        &[
            "serve",
            "--plant",
            "loopback",
            "--mode",
            "lockstep",
            "--prefix",
            &prefix,
            "--scenario",
            "task1",
            "--duration-s",
            RUN_S,
        ],
        &dir.path().join("plant.log"),
    );
    recorder.record_until(Duration::from_secs(60), |s| s.len() >= TICKS);
    assert!(
        plant.wait_exit(Duration::from_secs(30)).success(),
        "{}",
        plant.stderr()
    );
    assert!(
        plant.stderr().contains("loopback plant"),
        "{}",
        plant.stderr()
    );
    assert!(
        controller.wait_exit(Duration::from_secs(10)).success(),
        "{}",
        controller.stderr()
    );

    let ticks = &recorder.samples;
    assert_eq!(ticks.len(), TICKS, "telemetry of every tick");
    for (k, t) in ticks.iter().enumerate() {
        assert_eq!(
            t.state_seq, k as u64,
            "tick {k} answered state {}",
            t.state_seq
        );
        assert_eq!(t.mode, CommandMode::Normal as u32, "SAFE at tick {k}");
    }
    let last = ticks.last().unwrap();
    assert!(StateFlags(last.state_flags).contains(StateFlags::RUN_END));

    for (i, &load) in LOOPBACK_LOAD.iter().enumerate() {
        let bound = load.abs() / (K_MIN * SURFACE_SLOPE);
        let (worst_tick, worst) = ticks
            .iter()
            .map(|t| (t.q[i] - t.reference_pos[i]).abs())
            .enumerate()
            .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
        eprintln!("channel {i}: worst tracking error {worst:.3e} (bound {bound:.3e})");
        assert!(
            worst <= bound,
            "channel {i}: tracking error {worst:.3e} at tick {worst_tick} exceeds {bound:.3e}"
        );
        for t in &ticks[TICKS - SETTLED_TICKS..] {
            let off = (t.z3[i] - load).abs() / load.abs();
            assert!(
                off <= LOAD_ESTIMATE_TOLERANCE,
                "channel {i}: z3 = {} at tick {}, load {load}",
                t.z3[i],
                t.state_seq
            );
        }
    }
}
