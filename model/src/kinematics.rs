//! Vehicle kinematics with ZYX Euler angles (Fossen 2021, section 2.2):
//! `eta' = J(eta) nu`, `J = diag(R(Theta), T(Theta))`.
//!
//! `T(Theta)` is singular at pitch = +-90 degrees; there `cos(theta)` is floored at
//! [`MIN_COS_PITCH`] (keeping its sign) so that the plant stays finite, and q-coordinates
//! lose their meaning. A hovering AUV never gets there in the paper's tasks.

use nalgebra::{Matrix3, Vector3};

/// Smallest `|cos(pitch)|` used in `T(Theta)`.
pub const MIN_COS_PITCH: f64 = 1e-6;

/// Trigonometry of one attitude, computed once and shared by every matrix below.
#[derive(Debug, Clone, Copy)]
pub struct Attitude {
    sphi: f64,
    cphi: f64,
    sth: f64,
    cth: f64,
    spsi: f64,
    cpsi: f64,
}

impl Attitude {
    #[inline]
    pub fn new(roll: f64, pitch: f64, yaw: f64) -> Self {
        let (sphi, cphi) = roll.sin_cos();
        let (sth, cth) = pitch.sin_cos();
        let (spsi, cpsi) = yaw.sin_cos();
        let cth = if cth.abs() < MIN_COS_PITCH {
            MIN_COS_PITCH.copysign(cth)
        } else {
            cth
        };
        Self {
            sphi,
            cphi,
            sth,
            cth,
            spsi,
            cpsi,
        }
    }

    /// `R(Theta) = Rz(psi) Ry(theta) Rx(phi)`: body to NED (Fossen eq. 2.18).
    #[inline]
    pub fn rotation(&self) -> Matrix3<f64> {
        let Self {
            sphi,
            cphi,
            sth,
            cth,
            spsi,
            cpsi,
        } = *self;
        Matrix3::new(
            cpsi * cth,
            -spsi * cphi + cpsi * sth * sphi,
            spsi * sphi + cpsi * cphi * sth,
            spsi * cth,
            cpsi * cphi + sphi * sth * spsi,
            -cpsi * sphi + sth * spsi * cphi,
            -sth,
            cth * sphi,
            cth * cphi,
        )
    }

    /// `T(Theta)`: body angular velocity to Euler-angle rates (Fossen eq. 2.41).
    #[inline]
    pub fn rate_transform(&self) -> Matrix3<f64> {
        let (sphi, cphi, tth, cth) = (self.sphi, self.cphi, self.sth / self.cth, self.cth);
        Matrix3::new(
            1.0,
            sphi * tth,
            cphi * tth,
            0.0,
            cphi,
            -sphi,
            0.0,
            sphi / cth,
            cphi / cth,
        )
    }

    /// `T(Theta)^-1`: Euler-angle rates to body angular velocity.
    #[inline]
    pub fn rate_transform_inverse(&self) -> Matrix3<f64> {
        let (sphi, cphi, sth, cth) = (self.sphi, self.cphi, self.sth, self.cth);
        Matrix3::new(
            1.0,
            0.0,
            -sth,
            0.0,
            cphi,
            cth * sphi,
            0.0,
            -sphi,
            cth * cphi,
        )
    }

    /// The generalized force of a body wrench `[X, Y, Z, K, M, N]`: `tau_q = J^-T tau_b`,
    /// i.e. `f_q = R f_b` on the NED position and `tau_q = (T^-1)' tau_b` on the Euler
    /// angles (the power `tau_q' q' = tau_b' nu` is the same in both).
    #[inline]
    pub fn generalized_force(&self, body: &[f64; 6]) -> [f64; 6] {
        let f = self.rotation() * Vector3::new(body[0], body[1], body[2]);
        let t = self.rate_transform_inverse().transpose() * Vector3::new(body[3], body[4], body[5]);
        [f[0], f[1], f[2], t[0], t[1], t[2]]
    }

    /// The body wrench of a generalized force, the inverse of [`Self::generalized_force`]:
    /// `f_b = R' f_q`, `tau_b = T' tau_q`.
    #[inline]
    pub fn body_wrench(&self, generalized: &[f64; 6]) -> [f64; 6] {
        let f = self.rotation().transpose()
            * Vector3::new(generalized[0], generalized[1], generalized[2]);
        let t = self.rate_transform().transpose()
            * Vector3::new(generalized[3], generalized[4], generalized[5]);
        [f[0], f[1], f[2], t[0], t[1], t[2]]
    }

    /// `d/dt T(Theta)` for Euler-angle rates `euler_rates`: what turns `T w' ` into the
    /// Euler-angle acceleration, `Theta'' = T w' + T' w`.
    #[inline]
    pub fn rate_transform_derivative(&self, euler_rates: &Vector3<f64>) -> Matrix3<f64> {
        let (sphi, cphi, sth, cth) = (self.sphi, self.cphi, self.sth, self.cth);
        let (dphi, dth) = (euler_rates[0], euler_rates[1]);
        let tth = sth / cth;
        let sec2 = 1.0 / (cth * cth);
        let d_dphi = Matrix3::new(
            0.0,
            cphi * tth,
            -sphi * tth,
            0.0,
            -sphi,
            -cphi,
            0.0,
            cphi / cth,
            -sphi / cth,
        );
        let d_dth = Matrix3::new(
            0.0,
            sphi * sec2,
            cphi * sec2,
            0.0,
            0.0,
            0.0,
            0.0,
            sphi * tth / cth,
            cphi * tth / cth,
        );
        d_dphi * dphi + d_dth * dth
    }
}
