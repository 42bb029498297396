//! The ADRC family's input gains from the controller's nominal model, every tick
//! (`b0_mode = "model"`).
//!
//! Each channel's observer models `y'' = b0 u + xi` (eq. 23). The gain the plant actually has
//! is `(M(q)^-1)_ii` (eq. 16, 24: `M` depends on the configuration, and on the payload the arm
//! holds), so a fixed `b0` is right at one configuration only. While Task I's 3.25 kg payload
//! is held, the joints' true gains drop to a fraction of the unloaded ones, and an ADRC loop
//! whose `b0` is larger than the plant's is lightly damped, not merely slow (docs/model.md).
//! This evaluates the nominal `M(q)` at the measured configuration, with the payload the
//! controller is told it holds (the scenario's payload events, read like the reference), and
//! takes the diagonal of its inverse.
//!
//! The nominal model is the controller's own copy (`auvms_model`), not the plant's: it may
//! differ from the plant (a sweep perturbs the plant against it). Evaluated in place: no
//! allocation after construction, about as much work as one of the simulator's mass matrices.

use auvms_model::mass::MassFactor;
use auvms_model::{AuvmsModel, ModelParams, PayloadModel, DOF};

use crate::adrc::InputCoupling;

use crate::CHANNELS;

/// A payload the controller is told the arm holds from `attach_s` to `detach_s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeldPayload {
    pub mass_kg: f64,
    pub density_kg_m3: f64,
    /// Times of the run when it is picked up and let go, s (`f64::INFINITY`: never let go).
    pub attach_s: f64,
    pub detach_s: f64,
}

/// The nominal model and the payload schedule: `b0(q, t)` per channel.
#[derive(Debug, Clone)]
pub struct InputGainModel {
    model: AuvmsModel,
    /// The schedule and each payload's derived inertia, built once.
    payloads: Vec<(HeldPayload, PayloadModel)>,
    /// The last gains computed; kept when a configuration has none (a non-finite `q`).
    last: [f64; CHANNELS],
    /// The last coupling computed, likewise.
    last_coupling: Option<InputCoupling>,
}

impl InputGainModel {
    /// The model `params` (validated by its loader) with `payloads` held on schedule;
    /// `initial_q` gives the gains until the first tick.
    pub fn new(params: &ModelParams, payloads: &[HeldPayload], initial_q: &[f64; DOF]) -> Self {
        let model = AuvmsModel::new(params);
        let payloads = payloads
            .iter()
            .map(|held| (*held, model.payload(held.mass_kg, held.density_kg_m3)))
            .collect();
        let mut gains = Self {
            model,
            payloads,
            last: [1.0; CHANNELS],
            last_coupling: None,
        };
        gains.last = gains
            .model
            .input_gains(initial_q, gains.held(0.0))
            .unwrap_or(gains.last);
        gains
    }

    /// The payload held at `time_s`: the first whose window contains it.
    fn held(&self, time_s: f64) -> Option<&PayloadModel> {
        self.payloads
            .iter()
            .find(|(held, _)| time_s >= held.attach_s && time_s < held.detach_s)
            .map(|(_, model)| model)
    }

    /// `(M(q)^-1)_ii` at the measured `q` with the payload held at `time_s`. A configuration
    /// whose mass matrix cannot be factored (not finite) keeps the last gains.
    pub fn gains(&mut self, q: &[f64; DOF], time_s: f64) -> [f64; CHANNELS] {
        if let Some(gains) = self.model.input_gains(q, self.held(time_s)) {
            if gains.iter().all(|g| g.is_finite() && *g > 0.0) {
                self.last = gains;
            }
        }
        self.last
    }
}

impl InputGainModel {
    /// The nominal `M(q)` and its inverse at the measured `q` with the payload held at
    /// `time_s` (`b0_mode = "decoupled"`). A configuration whose mass matrix cannot be
    /// factored keeps the last coupling; `None` only if there never was one.
    pub fn coupling(&mut self, q: &[f64; DOF], time_s: f64) -> Option<&InputCoupling> {
        let m = self.model.mass_matrix(q, self.held(time_s));
        if let Some(factor) = MassFactor::new(&m) {
            let coupling = InputCoupling {
                m: std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)])),
                m_inv: factor.inverse(),
            };
            if coupling.m_inv.iter().flatten().all(|v| v.is_finite()) {
                self.last_coupling = Some(coupling);
            }
        }
        self.last_coupling.as_ref()
    }

    /// The command that holds the vehicle and arm still at `q`, with the payload held at
    /// `time_s`: no hull wrench, and on each joint the torque that cancels the nominal
    /// model's weight and buoyancy about it (the joint entries of `G(q)`, eq. 1). A
    /// controller's safe command `hold`; zero wherever the model gives no finite value.
    pub fn holding_command(&self, q: &[f64; DOF], time_s: f64) -> [f64; CHANNELS] {
        let restoring = self.model.joint_restoring_torques(q, self.held(time_s));
        let joints = DOF - restoring.len();
        std::array::from_fn(|i| match i.checked_sub(joints) {
            Some(j) if restoring[j].is_finite() => -restoring[j],
            _ => 0.0,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const Q0: [f64; DOF] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.047, 0.524, 0.349];

    fn with_payload() -> InputGainModel {
        let held = HeldPayload {
            mass_kg: 3.25,
            density_kg_m3: 2700.0,
            attach_s: 5.0,
            detach_s: 10.0,
        };
        InputGainModel::new(&auvms_model::default_model(), &[held], &Q0)
    }

    #[test]
    fn a_held_payload_lowers_the_joints_input_gains_while_it_is_held() {
        let mut gains = with_payload();
        let before = gains.gains(&Q0, 4.0);
        let held = gains.gains(&Q0, 6.0);
        let after = gains.gains(&Q0, 11.0);
        for joint in 6..9 {
            assert!(
                held[joint] < 0.9 * before[joint],
                "joint {joint}: {} held, {} before",
                held[joint],
                before[joint]
            );
            assert_eq!(after[joint], before[joint]);
        }
    }

    #[test]
    fn the_gains_follow_the_configuration() {
        let mut gains = with_payload();
        let stretched = gains.gains(&Q0, 0.0);
        let mut folded = Q0;
        folded[7] = 1.2;
        folded[8] = 1.2;
        let folded = gains.gains(&folded, 0.0);
        assert!(
            (folded[6] - stretched[6]).abs() > 0.2 * stretched[6],
            "joint 1: {} folded, {} stretched",
            folded[6],
            stretched[6]
        );
    }

    #[test]
    fn the_coupling_inverts_the_mass_matrix() {
        let mut gains = with_payload();
        let coupling = *gains.coupling(&Q0, 6.0).expect("a finite configuration");
        let u = [10.0, -5.0, 3.0, 1.0, -2.0, 0.5, 4.0, -3.0, 1.0];
        let back = coupling.force(&coupling.acceleration(&u));
        for i in 0..CHANNELS {
            assert!(
                (back[i] - u[i]).abs() < 1e-9 * u[i].abs().max(1.0),
                "channel {i}"
            );
        }
        let diagonal = gains.gains(&Q0, 6.0);
        for (i, gain) in diagonal.iter().enumerate() {
            let relative = (coupling.m_inv[i][i] - gain).abs() / gain;
            assert!(relative < 1e-12, "channel {i}");
        }
    }

    #[test]
    fn the_holding_command_cancels_the_held_payloads_weight_on_the_joints_only() {
        let gains = with_payload();
        assert_eq!(gains.holding_command(&Q0, 4.0), [0.0; CHANNELS]);
        let held = gains.holding_command(&Q0, 6.0);
        assert_eq!(held[..6], [0.0; 6]);
        // Joint 2 lifts the payload's net weight, about 20 N, on a lever of the order of 1 m.
        assert!(held[7].abs() > 1.0, "joint 2: {}", held[7]);
        let mut bad = Q0;
        bad[7] = f64::NAN;
        assert!(gains
            .holding_command(&bad, 6.0)
            .iter()
            .all(|u| u.is_finite()));
    }

    #[test]
    fn a_non_finite_configuration_keeps_the_last_gains() {
        let mut gains = with_payload();
        let good = gains.gains(&Q0, 0.0);
        let mut bad = Q0;
        bad[6] = f64::NAN;
        assert_eq!(gains.gains(&bad, 0.0), good);
    }
}
