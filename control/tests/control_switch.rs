//! Switching laws mid-run (`Controller::take_over`): on a closed loop with a moving reference
//! and a disturbance, every law hands over to every other one without a step in the command.
//!
//! The step at a switch is compared with the laws' own tick-to-tick change: the largest change
//! of the command over the ticks before the switch (the outgoing law, unswitched) and the
//! largest over the ticks after it (the incoming law settling into its own output). All changes
//! are normalised by the channel's actuator limit and taken as the maximum over channels.
#![allow(clippy::needless_range_loop)]

use crate::control_support::{DoubleIntegrator, H};
use auvms_control::config::DEFAULT_B0;
use auvms_control::reference::ReferenceSample;
use auvms_control::CHANNELS;
use auvms_control::{AnyController, Controller, ControllerConfig, ControllerKind};

const LIMITS: [f64; CHANNELS] = [
    1000.0, 1000.0, 1000.0, 300.0, 300.0, 300.0, 150.0, 150.0, 150.0,
];
/// The true input gain is 80% of the nominal one.
const GAIN_MISMATCH: f64 = 0.8;
/// A constant disturbance per channel, m/s^2 and rad/s^2.
const DISTURBANCE: [f64; CHANNELS] = [0.5, -0.5, 0.5, 1.0, -1.0, 1.0, 2.0, -2.0, 2.0];
/// Reference: a slow sine per channel around zero, amplitude (m, rad) and angular rate.
const AMPLITUDE: [f64; CHANNELS] = [0.2, 0.2, 0.2, 0.1, 0.1, 0.1, 0.3, 0.3, 0.3];
const RATE_RAD_S: f64 = 0.5;
/// Ticks the outgoing law runs before the switch (settled), and the window after it.
const BEFORE: usize = 3000;
const AFTER: usize = 1000;
/// The window before the switch in which the outgoing law's own changes are taken.
const WINDOW: usize = 200;

fn reference(k: usize) -> ReferenceSample {
    let t = k as f64 * H;
    let (s, c) = (RATE_RAD_S * t).sin_cos();
    ReferenceSample {
        pos: AMPLITUDE.map(|a| a * s),
        vel: AMPLITUDE.map(|a| a * RATE_RAD_S * c),
        acc: AMPLITUDE.map(|a| -a * RATE_RAD_S * RATE_RAD_S * s),
    }
}

fn law(kind: ControllerKind) -> AnyController {
    AnyController::from_config(&ControllerConfig::default_for(kind), &LIMITS).unwrap()
}

/// max over channels of |a - b| / limit.
fn step_size(a: &[f64; CHANNELS], b: &[f64; CHANNELS]) -> f64 {
    (0..CHANNELS)
        .map(|i| (a[i] - b[i]).abs() / LIMITS[i])
        .fold(0.0, f64::max)
}

/// The commands of a run of `from` that switches to `to` at tick `BEFORE`, handing over with
/// `hand_over`.
fn commands(
    from: ControllerKind,
    to: Option<ControllerKind>,
    hand_over: impl Fn(
        &mut AnyController,
        &DoubleIntegrator,
        &ReferenceSample,
        &[f64; CHANNELS],
        &[f64; CHANNELS],
    ),
) -> Vec<[f64; CHANNELS]> {
    let b = DEFAULT_B0.map(|b| GAIN_MISMATCH * b);
    let mut plant = DoubleIntegrator::at_rest(b, [0.0; CHANNELS], LIMITS);
    let mut active = law(from);
    active.reset(&plant.measure(), &[0.0; CHANNELS]);
    let mut applied = [0.0; CHANNELS];
    let mut out = Vec::with_capacity(BEFORE + AFTER);
    for k in 0..BEFORE + AFTER {
        let r = reference(k);
        if k == BEFORE {
            if let Some(to) = to {
                let mut next = law(to);
                let last = *out.last().unwrap();
                hand_over(&mut next, &plant, &r, &applied, &last);
                active = next;
            }
        }
        let u = active.step(&plant.measure(), &r, &applied).unwrap().u;
        applied = plant.advance(&u, &DISTURBANCE);
        out.push(u);
    }
    out
}

fn take_over(
    c: &mut AnyController,
    p: &DoubleIntegrator,
    r: &ReferenceSample,
    applied: &[f64; CHANNELS],
    last: &[f64; CHANNELS],
) {
    c.take_over(&p.measure(), r, applied, last);
}

/// Largest tick-to-tick change over `range` of `u`.
fn largest_change(u: &[[f64; CHANNELS]], range: std::ops::Range<usize>) -> f64 {
    range
        .map(|k| step_size(&u[k], &u[k - 1]))
        .fold(0.0, f64::max)
}

#[test]
fn every_switch_between_two_laws_is_no_larger_than_the_laws_own_tick_to_tick_change() {
    for from in ControllerKind::ALL {
        for to in ControllerKind::ALL.into_iter().filter(|&k| k != from) {
            let u = commands(from, Some(to), take_over);
            let at_switch = step_size(&u[BEFORE], &u[BEFORE - 1]);
            let before = largest_change(&u, BEFORE - WINDOW..BEFORE);
            let after = largest_change(&u, BEFORE + 1..BEFORE + WINDOW);
            let unswitched = commands(to, None, take_over);
            let own = largest_change(&unswitched, BEFORE - WINDOW..BEFORE + WINDOW);
            eprintln!(
                "{from} -> {to}: step at the switch {at_switch:.2e}, largest change before \
                 {before:.2e}, after {after:.2e}; {to} unswitched {own:.2e} (of the limit)"
            );
            assert!(
                at_switch <= before.max(after),
                "{from} -> {to}: step {at_switch:e} at the switch, largest change around it \
                 {:e}",
                before.max(after)
            );
            assert!(
                at_switch <= before,
                "{from} -> {to}: step {at_switch:e} at the switch, {from}'s own largest change \
                 before it {before:e}"
            );
        }
    }
}

#[test]
fn a_switch_by_reset_alone_would_step_the_command() {
    // What `take_over` is for: restarting the incoming law with `reset` (a plant at rest held
    // by the last force) steps the command when the reference moves and the plant tracks it.
    let reset = |c: &mut AnyController,
                 p: &DoubleIntegrator,
                 _: &ReferenceSample,
                 _: &[f64; CHANNELS],
                 last: &[f64; CHANNELS]| c.reset(&p.measure(), last);
    let u = commands(ControllerKind::Fsmadrc, Some(ControllerKind::Pid), reset);
    let at_switch = step_size(&u[BEFORE], &u[BEFORE - 1]);
    let before = largest_change(&u, BEFORE - WINDOW..BEFORE);
    assert!(
        at_switch > before,
        "reset alone: step {at_switch:e}, largest change before {before:e}"
    );
}
