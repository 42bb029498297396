//! Classic fourth-order Runge-Kutta over one sub-step.

use crate::dynamics::StateVector;

/// One RK4 step of `x' = f(t, x)` from `(t, x)` by `h`; `None` if `f` fails at any stage.
pub fn rk4_step<F>(x: &StateVector, t: f64, h: f64, mut f: F) -> Option<StateVector>
where
    F: FnMut(f64, &StateVector) -> Option<StateVector>,
{
    let k1 = f(t, x)?;
    rk4_step_from(x, &k1, t, h, f)
}

/// [`rk4_step`] with the first stage `k1 = f(t, x)` already known.
pub fn rk4_step_from<F>(
    x: &StateVector,
    k1: &StateVector,
    t: f64,
    h: f64,
    mut f: F,
) -> Option<StateVector>
where
    F: FnMut(f64, &StateVector) -> Option<StateVector>,
{
    let k1 = *k1;
    let k2 = f(t + 0.5 * h, &(x + k1 * (0.5 * h)))?;
    let k3 = f(t + 0.5 * h, &(x + k2 * (0.5 * h)))?;
    let k4 = f(t + h, &(x + k3 * h))?;
    Some(x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0))
}
