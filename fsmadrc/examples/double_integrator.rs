//! FSMADRC on a double integrator `y'' = b u + d(t)` whose input gain the controller knows only
//! roughly (`b0 = 0.8 b`) and whose disturbance it does not know at all: a step of the set point,
//! then a disturbance switched on, with the actuator saturating.
//!
//!     cargo run --release -p fsmadrc --example double_integrator

use fsmadrc::{ChannelReference, Estimator, Fsmadrc, TunerRanges};

/// Sample period, s.
const H: f64 = 1e-3;
/// The plant's true input gain, 1/kg.
const B: f64 = 0.5;
/// Actuator limit, N.
const U_MAX: f64 = 20.0;

fn main() {
    let b0 = 0.8 * B;
    let mut controller = Fsmadrc::<1>::new(&[TunerRanges::default()], &[10.0], &[b0], H);
    let (mut y, mut v, mut u) = (0.0, 0.0, 0.0);
    controller.reset(&[y], &[u]);
    // z3 estimates the total disturbance xi = y'' - b0 u = d + (b - b0) u: the unknown force and
    // what the wrong input gain leaves of the input.
    println!(
        "  t (s)   y (m)     error (m)   u (N)    k (1/s)  w_o (rad/s)  z3 (m/s^2)  xi (m/s^2)"
    );
    for tick in 0..=6000 {
        let t = f64::from(tick) * H;
        let target = ChannelReference {
            pos: if t < 0.5 { 0.0 } else { 0.2 },
            vel: 0.0,
            acc: 0.0,
        };
        // A disturbance from t = 3 s on, a force of 4 N against the motion and a swell.
        let d = if t < 3.0 {
            0.0
        } else {
            -4.0 * B + 0.5 * (2.0 * t).sin()
        };
        let command = controller.step(&[y], &[target], &[u]);
        // The actuator saturates; the observer is fed what it applied.
        u = command.u[0].clamp(-U_MAX, U_MAX);
        if tick % 500 == 0 {
            let z3 = controller.observers()[0].state()[2];
            let xi = d + (B - b0) * u;
            println!(
                "{t:7.2} {y:8.4} {:11.2e} {u:8.3} {:8.3} {:11.1} {z3:11.4} {xi:11.4}",
                target.pos - y,
                command.k[0],
                command.w_o[0],
            );
        }
        // The plant over one period, the input held.
        let a = B * u + d;
        y += H * v + 0.5 * H * H * a;
        v += H * a;
    }
}
