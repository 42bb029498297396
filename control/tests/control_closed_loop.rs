//! Every controller in closed loop with a nine-channel double integrator `y'' = b u + d`:
//! bumpless start, tracking under a step disturbance, how fast FSMADRC and PID reject it, and
//! what a controller does with bad or extreme input.
// Channel loops index several arrays in step; an index reads best.
#![allow(clippy::needless_range_loop)]

use crate::control_support::{hold, run, DoubleIntegrator, H};
use auvms_control::cflc::fuzzy_surface;
use auvms_control::config::DEFAULT_B0;
use auvms_control::reference::ReferenceSample;
use auvms_control::CHANNELS;
use auvms_control::{AnyController, Controller, ControllerConfig, ControllerKind};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::f64::consts::{FRAC_PI_3, FRAC_PI_6, PI};

/// The shipped scenarios' actuator limits (N for x, y, z; N m for the rest).
const LIMITS: [f64; CHANNELS] = [
    1000.0, 1000.0, 1000.0, 300.0, 300.0, 300.0, 150.0, 150.0, 150.0,
];
/// Task I's start: position, level attitude, joints at (60, 30, 20) degrees.
const START: [f64; CHANNELS] = [
    0.012,
    -4.71,
    -2.885,
    0.0,
    0.0,
    0.0,
    FRAC_PI_3,
    FRAC_PI_6,
    PI / 9.0,
];
/// The true input gain is 80% of the nominal one, a model error the controllers must absorb.
const GAIN_MISMATCH: f64 = 0.8;
/// A step disturbance per channel, m/s^2 and rad/s^2.
const DISTURBANCE: [f64; CHANNELS] = [0.5, -0.5, 0.5, 1.0, -1.0, 1.0, 2.0, -2.0, 2.0];
/// A reference offset per channel from the start (m, rad), inside the tuner's error range.
const OFFSET: [f64; CHANNELS] = [0.05, -0.05, 0.05, 0.05, -0.05, 0.05, 0.1, -0.1, 0.1];

fn controller(kind: ControllerKind) -> AnyController {
    AnyController::from_config(&ControllerConfig::default_for(kind), &LIMITS)
        .expect("the shipped config builds")
}

/// `kind` with the gains designed for a double integrator of gain `b0` (the gain types'
/// `Default`: pole placement for PID, CFLC and the computed-torque PID, the tuner's zero-error gains for the fixed ADRC
/// laws, the paper's settings for FSMADRC) rather than the shipped ones, which `auvms tune`
/// fitted to the coupled plant.
fn designed_for_the_double_integrator(kind: ControllerKind) -> AnyController {
    use auvms_control::config::{
        CflcGains, CtPidGains, FsmadrcGains, LadrcGains, PidGains, SmadrcGains,
    };
    let mut config = ControllerConfig::default_for(kind);
    config.ctpid = CtPidGains::default();
    config.fsmadrc = FsmadrcGains::paper();
    config.pid = PidGains::default();
    config.cflc = CflcGains::default();
    config.smadrc = SmadrcGains::default();
    config.ladrc = LadrcGains::default();
    AnyController::from_config(&config, &LIMITS).expect("the designed config builds")
}

fn true_gain() -> [f64; CHANNELS] {
    DEFAULT_B0.map(|b| GAIN_MISMATCH * b)
}

fn ticks(seconds: f64) -> usize {
    (seconds / H).round() as usize
}

#[test]
fn starting_on_a_plant_held_at_rest_gives_no_output_step() {
    // Channels with a constant load (like a payload's weight) held by `u_hold`.
    let load = DISTURBANCE;
    let b = true_gain();
    let u_hold: [f64; CHANNELS] = std::array::from_fn(|i| -load[i] / b[i]);
    for kind in ControllerKind::ALL {
        let mut plant = DoubleIntegrator::at_rest(b, START, LIMITS);
        let mut c = controller(kind);
        c.reset(&plant.measure(), &u_hold);
        let mut applied = u_hold;
        let mut worst_step = 0.0_f64;
        run(
            &mut c,
            &mut plant,
            &hold(START),
            &mut applied,
            500,
            |_| load,
            |k, _, out| {
                for i in 0..CHANNELS {
                    let step = (out.u[i] - u_hold[i]).abs() / u_hold[i].abs();
                    if k == 0 {
                        assert!(
                            step < 1e-12,
                            "{kind}: first output on channel {i} jumps by {step:e}"
                        );
                    }
                    worst_step = worst_step.max(step);
                }
            },
        )
        .expect("finite inputs");
        assert!(
            worst_step < 1e-9,
            "{kind}: output drifts by {worst_step:e} of the holding force"
        );
        for i in 0..CHANNELS {
            assert!(
                (plant.q[i] - START[i]).abs() < 1e-9,
                "{kind}: channel {i} moved"
            );
        }
    }
}

/// Where a PD-type fuzzy law settles under a constant disturbance: `b K_c U(e / e_max, 0) = -d`,
/// solved by bisection on the controller's own (monotone) surface.
fn cflc_offset(b: f64, k_c: f64, e_max: f64, d: f64) -> f64 {
    let (mut lo, mut hi) = (-e_max, e_max);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if b * k_c * fuzzy_surface(mid / e_max, 0.0) + d > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn every_controller_drives_the_plant_to_the_reference_through_a_step_disturbance() {
    const DISTURBANCE_AT_S: f64 = 2.0;
    const RUN_S: f64 = 8.0;
    /// Residual error allowed for the laws with integral action or disturbance estimation.
    const TOLERANCE: f64 = 1e-4;
    let target: [f64; CHANNELS] = std::array::from_fn(|i| START[i] + OFFSET[i]);
    let designed_cflc = auvms_control::config::CflcGains::default();
    for kind in ControllerKind::ALL {
        let mut plant = DoubleIntegrator::at_rest(true_gain(), START, LIMITS);
        let mut c = designed_for_the_double_integrator(kind);
        let mut applied = [0.0; CHANNELS];
        c.reset(&plant.measure(), &applied);
        let on_at = ticks(DISTURBANCE_AT_S);
        let disturbance = |k: usize| {
            if k >= on_at {
                DISTURBANCE
            } else {
                [0.0; CHANNELS]
            }
        };
        run(
            &mut c,
            &mut plant,
            &hold(target),
            &mut applied,
            ticks(RUN_S),
            disturbance,
            |_, _, _| {},
        )
        .expect("finite inputs");
        for i in 0..CHANNELS {
            let error = target[i] - plant.q[i];
            assert!(
                plant.qd[i].abs() < 1e-5,
                "{kind}: channel {i} still moving at {}",
                plant.qd[i]
            );
            if kind == ControllerKind::Cflc {
                // No integral action: a small offset where the fuzzy force balances the load.
                let cflc = &designed_cflc;
                let expected =
                    cflc_offset(true_gain()[i], cflc.k_c[i], cflc.e_max[i], DISTURBANCE[i]);
                assert!(
                    (error - expected).abs() < 1e-4,
                    "cflc: channel {i} offset {error} vs {expected}"
                );
                assert!(
                    error.abs() < 0.5 * OFFSET[i].abs(),
                    "cflc: channel {i} offset {error}"
                );
            } else {
                assert!(error.abs() < TOLERANCE, "{kind}: channel {i} error {error}");
            }
        }
    }
}

/// Peak deviation after a disturbance step on a plant held at its reference, and the time
/// until the deviation stays below `band`.
fn disturbance_response(
    kind: ControllerKind,
    band: &[f64; CHANNELS],
) -> ([f64; CHANNELS], [f64; CHANNELS]) {
    const QUIET_S: f64 = 0.5;
    const RUN_S: f64 = 5.0;
    let mut plant = DoubleIntegrator::at_rest(true_gain(), START, LIMITS);
    let mut c = controller(kind);
    let mut applied = [0.0; CHANNELS];
    c.reset(&plant.measure(), &applied);
    let on_at = ticks(QUIET_S);
    let mut peak = [0.0_f64; CHANNELS];
    let mut last_outside = [None; CHANNELS];
    run(
        &mut c,
        &mut plant,
        &hold(START),
        &mut applied,
        ticks(RUN_S),
        |k| {
            if k >= on_at {
                DISTURBANCE
            } else {
                [0.0; CHANNELS]
            }
        },
        |k, p, _| {
            for i in 0..CHANNELS {
                let deviation = (p.q[i] - START[i]).abs();
                peak[i] = peak[i].max(deviation);
                if deviation >= band[i] {
                    last_outside[i] = Some(k);
                }
            }
        },
    )
    .expect("finite inputs");
    // Zero when the deviation never left the band.
    let recovery = last_outside.map(|k| k.map_or(0.0, |k| (k + 1 - on_at) as f64 * H));
    (peak, recovery)
}

#[test]
fn fsmadrc_rejects_a_step_disturbance_faster_than_pid_with_the_shipped_gains() {
    // Margins the comparison must clear, not just the ordering. Measured with the shipped
    // (tuned, tuned.toml) PID gains: on the vehicle channels FSMADRC's peak is 4.7 to 23
    // times smaller; on the joints the tuned PID is so stiff that its peak is smaller than
    // FSMADRC's on th2 and th3, so the peak is compared on the vehicle only. FSMADRC is back
    // in the band 1.4 to 5.3 times sooner on every channel (0.34-0.91 s against 1.0-1.8 s):
    // the observer finds the disturbance within about 20 ms, and the velocity error let in
    // meanwhile decays at the sliding-mode poles -c and -k (about 10/s).
    const PEAK_RATIO: f64 = 4.0;
    const PEAK_CHANNELS: std::ops::Range<usize> = 0..6;
    const RECOVERY_RATIO: f64 = 1.25;
    // The band is a hundredth of PID's peak: tight enough that FSMADRC leaves it too.
    const BAND_OF_PID_PEAK: f64 = 1e-2;
    let (pid_peak, _) = disturbance_response(ControllerKind::Pid, &[f64::MAX; CHANNELS]);
    let band = pid_peak.map(|p| BAND_OF_PID_PEAK * p);
    let (pid_peak, pid_recovery) = disturbance_response(ControllerKind::Pid, &band);
    let (fsmadrc_peak, fsmadrc_recovery) = disturbance_response(ControllerKind::Fsmadrc, &band);
    for i in 0..CHANNELS {
        eprintln!(
            "channel {i}: peak PID {:.2e} FSMADRC {:.2e}; back within {:.1e} after PID {:.3} s FSMADRC {:.3} s",
            pid_peak[i], fsmadrc_peak[i], band[i], pid_recovery[i], fsmadrc_recovery[i]
        );
    }
    for i in PEAK_CHANNELS {
        assert!(
            fsmadrc_peak[i] * PEAK_RATIO < pid_peak[i],
            "channel {i}: peak {} vs PID {}",
            fsmadrc_peak[i],
            pid_peak[i]
        );
    }
    for i in 0..CHANNELS {
        assert!(
            fsmadrc_recovery[i] * RECOVERY_RATIO < pid_recovery[i],
            "channel {i}: recovery {} s vs PID {} s",
            fsmadrc_recovery[i],
            pid_recovery[i]
        );
    }
}

#[test]
fn fsmadrc_estimates_the_total_disturbance_and_reports_its_gains() {
    let mut plant = DoubleIntegrator::at_rest(DEFAULT_B0, START, LIMITS);
    let mut c = designed_for_the_double_integrator(ControllerKind::Fsmadrc);
    let mut applied = [0.0; CHANNELS];
    c.reset(&plant.measure(), &applied);
    let mut last = None;
    run(
        &mut c,
        &mut plant,
        &hold(START),
        &mut applied,
        ticks(1.0),
        |_| DISTURBANCE,
        |_, _, out| {
            last = Some(*out);
        },
    )
    .expect("finite inputs");
    let d = last.expect("ran").diagnostics;
    for i in 0..CHANNELS {
        assert!(
            (d.z3[i] - DISTURBANCE[i]).abs() < 1e-6,
            "channel {i}: z3 {}",
            d.z3[i]
        );
        assert!((1.0..=15.0).contains(&d.k[i]), "channel {i}: k {}", d.k[i]);
        assert!(
            (400.0..=1200.0).contains(&d.w_o[i]),
            "channel {i}: w_o {}",
            d.w_o[i]
        );
    }
}

#[test]
fn a_non_finite_input_is_refused_and_leaves_the_state_unchanged() {
    for kind in ControllerKind::ALL {
        let mut plant = DoubleIntegrator::at_rest(true_gain(), START, LIMITS);
        let mut c = controller(kind);
        let mut applied = [0.0; CHANNELS];
        c.reset(&plant.measure(), &applied);
        run(
            &mut c,
            &mut plant,
            &hold(START),
            &mut applied,
            50,
            |_| DISTURBANCE,
            |_, _, _| {},
        )
        .expect("finite inputs");
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for (what, channel) in [
                ("q", 4),
                ("qd", 0),
                ("pos", 8),
                ("vel", 2),
                ("acc", 5),
                ("u", 7),
            ] {
                let mut m = plant.measure();
                let mut r = hold(START);
                let mut u = applied;
                match what {
                    "q" => m.q[channel] = bad,
                    "qd" => m.qd[channel] = bad,
                    "pos" => r.pos[channel] = bad,
                    "vel" => r.vel[channel] = bad,
                    "acc" => r.acc[channel] = bad,
                    _ => u[channel] = bad,
                }
                let before = c.clone();
                let error = c
                    .step(&m, &r, &u)
                    .expect_err("a non-finite input is refused");
                assert_eq!(error.channel, channel, "{kind}: {what}");
                assert_eq!(c, before, "{kind}: state changed by a refused {what}");
            }
        }
    }
}

#[test]
fn extreme_finite_inputs_never_give_a_non_finite_output() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0xBAD_1257);
    for kind in ControllerKind::ALL {
        let mut c = controller(kind);
        let plant = DoubleIntegrator::at_rest(true_gain(), START, LIMITS);
        c.reset(&plant.measure(), &[0.0; CHANNELS]);
        for _ in 0..2000 {
            let huge = |rng: &mut Xoshiro256PlusPlus| {
                rng.random_range(-1.0..1.0) * 10f64.powf(rng.random_range(0.0..308.0))
            };
            let mut m = plant.measure();
            let mut r = hold(START);
            let mut u = [0.0; CHANNELS];
            for i in 0..CHANNELS {
                m.q[i] = huge(&mut rng);
                m.qd[i] = huge(&mut rng);
                r.pos[i] = huge(&mut rng);
                r.vel[i] = huge(&mut rng);
                r.acc[i] = huge(&mut rng);
                u[i] = huge(&mut rng);
            }
            let before = c.clone();
            match c.step(&m, &r, &u) {
                Ok(out) => {
                    for i in 0..CHANNELS {
                        assert!(
                            out.u[i].is_finite() && out.u[i].abs() <= LIMITS[i],
                            "{kind}: u {}",
                            out.u[i]
                        );
                    }
                }
                Err(_) => assert_eq!(c, before, "{kind}: state changed by a refused step"),
            }
        }
    }
}

#[test]
fn the_tighter_of_config_and_actuator_limits_bounds_the_output() {
    const CONFIG_LIMIT: f64 = 20.0;
    // Far enough that every law asks for more than every limit, whatever its b0.
    let far = hold(START.map(|q| q + 1.0e4));
    for kind in ControllerKind::ALL {
        let mut config = ControllerConfig::default_for(kind);
        let mut config_limits = [1e6; CHANNELS];
        config_limits[0] = CONFIG_LIMIT;
        config.output_limits = Some(config_limits);
        let mut c = AnyController::from_config(&config, &LIMITS).expect("valid");
        let plant = DoubleIntegrator::at_rest(true_gain(), START, LIMITS);
        c.reset(&plant.measure(), &[0.0; CHANNELS]);
        let out = c
            .step(&plant.measure(), &far, &[0.0; CHANNELS])
            .expect("finite");
        assert_eq!(
            out.u[0], CONFIG_LIMIT,
            "{kind}: config limit is tighter on channel 0"
        );
        for i in 1..CHANNELS {
            if kind == ControllerKind::Cflc {
                // Its largest output is K_c times the centroid of a fully fired PB set, 8/9.
                assert!(
                    out.u[i] <= LIMITS[i],
                    "cflc: channel {i} beyond its actuator limit"
                );
            } else {
                assert_eq!(
                    out.u[i], LIMITS[i],
                    "{kind}: actuator limit is tighter on channel {i}"
                );
            }
        }
    }
}

#[test]
fn pid_leaves_saturation_as_soon_as_the_error_vanishes() {
    // A stuck actuator (b = 0) keeps the error up for three seconds with the output pinned at
    // its limit; the clamped integral must not have wound up meanwhile.
    const STUCK_S: f64 = 3.0;
    // Limits well below what the PID asks for at the offset, so every channel saturates at
    // once whatever its b0: an acceleration authority of 1 m/s^2 (rad/s^2) per channel.
    const STUCK_AUTHORITY: f64 = 1.0;
    let limits = DEFAULT_B0.map(|b| STUCK_AUTHORITY / b);
    let mut plant = DoubleIntegrator::at_rest([0.0; CHANNELS], START, limits);
    let mut c =
        AnyController::from_config(&ControllerConfig::default_for(ControllerKind::Pid), &limits)
            .expect("valid config");
    let mut applied = [0.0; CHANNELS];
    c.reset(&plant.measure(), &applied);
    let target: [f64; CHANNELS] = std::array::from_fn(|i| START[i] + OFFSET[i]);
    run(
        &mut c,
        &mut plant,
        &hold(target),
        &mut applied,
        ticks(STUCK_S),
        |_| [0.0; CHANNELS],
        |_, _, _| {},
    )
    .expect("finite inputs");
    for i in 0..CHANNELS {
        assert_eq!(
            applied[i].abs(),
            limits[i],
            "channel {i} should be saturated"
        );
    }
    let out = c
        .step(&plant.measure(), &hold(START), &applied)
        .expect("finite");
    for i in 0..CHANNELS {
        assert!(
            out.u[i].abs() < limits[i],
            "channel {i}: still saturated at {}",
            out.u[i]
        );
    }
}

#[test]
fn fed_the_applied_input_the_observer_keeps_the_disturbance_while_the_actuator_saturates() {
    // The plant's actuators are far weaker than the controller was told, so every command
    // toward a reference a metre away saturates at the plant; the observer, fed what was
    // applied, still sees the true disturbance rather than the force it asked for.
    const WEAK_AUTHORITY: f64 = 0.1;
    const SATURATED_S: f64 = 0.5;
    let load = [0.02; CHANNELS];
    // Enough force for 0.1 m/s^2 (or rad/s^2): in half a second the plant moves about 1 cm.
    let weak_limits = DEFAULT_B0.map(|b| WEAK_AUTHORITY / b);
    let mut plant = DoubleIntegrator::at_rest(DEFAULT_B0, START, weak_limits);
    let mut c = controller(ControllerKind::Fsmadrc);
    let mut applied = [0.0; CHANNELS];
    c.reset(&plant.measure(), &applied);
    let far = hold(START.map(|q| q + 1.0));
    let mut last = None;
    run(
        &mut c,
        &mut plant,
        &far,
        &mut applied,
        ticks(SATURATED_S),
        |_| load,
        |_, _, out| {
            last = Some(*out);
        },
    )
    .expect("finite inputs");
    let out = last.expect("ran");
    for i in 0..CHANNELS {
        assert!(
            out.u[i] > weak_limits[i],
            "channel {i}: command {} not saturating",
            out.u[i]
        );
        assert_eq!(applied[i], weak_limits[i]);
        let z3 = out.diagnostics.z3[i];
        assert!(
            (z3 - load[i]).abs() < 1e-6,
            "channel {i}: z3 {z3} vs {}",
            load[i]
        );
    }
}

/// Tracks a reference gliding from `START` at `GLIDE` (m/s, rad/s) against `DISTURBANCE` until
/// settled, then an outage of `OUTAGE_TICKS` with zero force (the loop SAFE), then `pick_up`
/// and 0.2 s more. Returns, per channel, the largest |u| and the largest tracking error after
/// the outage.
fn after_an_outage(
    kind: ControllerKind,
    pick_up: impl Fn(&mut AnyController, &DoubleIntegrator, &[f64; CHANNELS]),
) -> ([f64; CHANNELS], [f64; CHANNELS]) {
    const GLIDE: [f64; CHANNELS] = [0.3, -0.3, 0.2, 0.1, -0.1, 0.1, 0.3, -0.3, 0.3];
    const SETTLE_S: f64 = 2.0;
    const OUTAGE_TICKS: usize = 10;
    const AFTER_S: f64 = 0.2;
    let reference = |k: usize| ReferenceSample {
        pos: std::array::from_fn(|i| START[i] + GLIDE[i] * k as f64 * H),
        vel: GLIDE,
        acc: [0.0; CHANNELS],
    };
    let mut plant = DoubleIntegrator::at_rest(true_gain(), START, LIMITS);
    plant.qd = GLIDE;
    let mut c = designed_for_the_double_integrator(kind);
    let mut applied = [0.0; CHANNELS];
    c.reset(&plant.measure(), &applied);
    let mut k = 0;
    let tick = |c: &mut AnyController,
                plant: &mut DoubleIntegrator,
                applied: &mut [f64; CHANNELS],
                k: usize| {
        let out = c
            .step(&plant.measure(), &reference(k), applied)
            .expect("finite inputs");
        *applied = plant.advance(&out.u, &DISTURBANCE);
        out
    };
    while k < ticks(SETTLE_S) {
        tick(&mut c, &mut plant, &mut applied, k);
        k += 1;
    }
    for _ in 0..OUTAGE_TICKS {
        applied = plant.advance(&[0.0; CHANNELS], &DISTURBANCE);
        k += 1;
    }
    pick_up(&mut c, &plant, &applied);
    let (mut peak_u, mut peak_error) = ([0.0_f64; CHANNELS], [0.0_f64; CHANNELS]);
    for _ in 0..ticks(AFTER_S) {
        let out = tick(&mut c, &mut plant, &mut applied, k);
        k += 1;
        for i in 0..CHANNELS {
            peak_u[i] = peak_u[i].max(out.u[i].abs());
            peak_error[i] = peak_error[i].max((plant.q[i] - reference(k).pos[i]).abs());
        }
    }
    (peak_u, peak_error)
}

#[test]
fn after_an_outage_resume_picks_up_where_reset_slams_to_the_limits() {
    // 10 ms without force while the plant glides: it keeps moving, and the disturbance is
    // still there. Reset assumes a plant at rest (z2 = 0): its first innovation reads the
    // motion of a period as a disturbance and the commands hit the actuator limits. Resumed,
    // the observers start from the measured rate with the disturbance estimate kept.
    let resumed = after_an_outage(ControllerKind::Fsmadrc, |c, p, applied| {
        c.resume(&p.measure(), applied)
    });
    let reset = after_an_outage(ControllerKind::Fsmadrc, |c, p, applied| {
        c.reset(&p.measure(), applied)
    });
    for i in 0..CHANNELS {
        eprintln!(
            "channel {i}: peak |u| resumed {:.1} reset {:.1} (limit {}); peak error resumed {:.2e} reset {:.2e}",
            resumed.0[i], reset.0[i], LIMITS[i], resumed.1[i], reset.1[i]
        );
    }
    // Measured: reset's peak force 11 to 17 times resume's (the translation channels at
    // their 1000 N limits), its peak tracking error 8 to 23 times.
    const AT_LEAST: f64 = 5.0;
    for i in 0..CHANNELS {
        assert!(
            resumed.0[i] * AT_LEAST < reset.0[i],
            "channel {i}: peak force"
        );
        assert!(
            resumed.1[i] * AT_LEAST < reset.1[i],
            "channel {i}: peak error"
        );
    }
    for i in 0..3 {
        assert!(
            reset.0[i] >= LIMITS[i],
            "channel {i}: reset did not saturate"
        );
        assert!(
            resumed.0[i] < 0.1 * LIMITS[i],
            "channel {i}: resumed near the limit"
        );
    }
}
