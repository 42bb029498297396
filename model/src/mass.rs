//! The mass matrix `M(q)` of the coupled vehicle-arm system (paper eq. 1), added mass inside,
//! and its factorisation.
//!
//! `M` is built in the quasi-velocities `zeta = [nu; theta']` (body velocity of the hull, joint
//! rates) by the composite-rigid-body algorithm; [`AuvmsModel::mass_matrix`] maps it to the
//! q-coordinates of the paper's eq. (1), `T^-T M_zeta T^-1`. Everything is on the stack, so
//! the controller can evaluate it every tick.

use nalgebra::{Matrix3, SMatrix, SVector, Vector6};

use crate::bodies::payload::PayloadModel;
use crate::bodies::{AuvmsModel, LINKS};
use crate::kinematics::Attitude;
use crate::params::ModelParams;
use crate::spatial::{rot_z, Placement};

/// Degrees of freedom: one per channel (the reference crate's channel count).
pub use auvms_reference::CHANNELS as DOF;
pub type Matrix9 = SMatrix<f64, DOF, DOF>;
pub type Vector9 = SVector<f64, DOF>;

/// Where every body is for one configuration.
#[derive(Debug, Clone, Copy)]
pub struct Frames {
    pub attitude: Attitude,
    /// Body 0 to NED.
    pub body_to_ned: Matrix3<f64>,
    /// Link i in its parent (the hull for link 0).
    pub placements: [Placement; LINKS],
    /// Each body's frame to NED: hull, links.
    pub to_ned: [Matrix3<f64>; LINKS + 1],
}

impl AuvmsModel {
    /// Frames of the configuration `q = [eta; theta]`.
    pub fn frames(&self, q: &[f64; DOF]) -> Frames {
        let attitude = Attitude::new(q[3], q[4], q[5]);
        let body_to_ned = attitude.rotation();
        let placements = self.placements(&[q[6], q[7], q[8]]);
        let mut to_ned = [body_to_ned; LINKS + 1];
        for i in 0..LINKS {
            to_ned[i + 1] = to_ned[i] * placements[i].rotation;
        }
        Frames {
            attitude,
            body_to_ned,
            placements,
            to_ned,
        }
    }

    /// Link i's frame in its parent (the hull for link 0) at the joint angles `joints_rad`.
    #[inline]
    pub fn placements(&self, joints_rad: &[f64; LINKS]) -> [Placement; LINKS] {
        let first = Placement {
            rotation: rot_z(joints_rad[0] + self.links[0].theta_offset_rad()),
            position: self.mount_m,
        };
        [
            first,
            self.links[0].child_placement(joints_rad[1], self.links[1].theta_offset_rad()),
            self.links[1].child_placement(joints_rad[2], self.links[2].theta_offset_rad()),
        ]
    }

    /// `M(theta)` in quasi-velocities by the composite-rigid-body algorithm, from the links'
    /// placements (the hull's attitude does not enter it).
    #[inline]
    pub fn mass_matrix_quasi(
        &self,
        placements: &[Placement; LINKS],
        payload: Option<&PayloadModel>,
    ) -> Matrix9 {
        // Composite inertias from the tip down, each built in place (no array of copies).
        let total = |i: usize| &self.body_inertia(i, payload).total;
        let third = total(3);
        let second = total(2) + placements[2].inertia_to_parent(third);
        let first = total(1) + placements[1].inertia_to_parent(&second);
        let hull = total(0) + placements[0].inertia_to_parent(&first);
        let mut m = Matrix9::zeros();
        m.fixed_view_mut::<6, 6>(0, 0).copy_from(&hull);
        let joint_columns: [Vector6<f64>; LINKS] = [
            first.column(5).into_owned(),
            second.column(5).into_owned(),
            third.column(5).into_owned(),
        ];
        for (k, column) in joint_columns.iter().enumerate() {
            let i = k + 1;
            // Force needed to give joint i unit acceleration, carried down the chain.
            let mut f = *column;
            let col = 5 + i;
            m[(col, col)] = f[5];
            for j in (1..=i).rev() {
                f = placements[j - 1].force_to_parent(&f);
                if j > 1 {
                    m[(5 + j - 1, col)] = f[5];
                    m[(col, 5 + j - 1)] = f[5];
                }
            }
            for r in 0..6 {
                m[(r, col)] = f[r];
                m[(col, r)] = f[r];
            }
        }
        m
    }

    /// `M(q)` in q-coordinates, `T^-T M_zeta T^-1`: the paper's `M(q)` of eq. (1), whose
    /// inverse's diagonal gives the input gains `b_i = (M^-1)_ii` (eq. 23-24).
    ///
    /// `T^-1 = diag(R^T, T_Theta^-1, 1)` is block diagonal, so the congruence is worked per
    /// 3x3 block, `D_a^T M_ab D_b`, skipping the zero blocks and the identity: the same sums
    /// in the same order as the dense 9x9 products (bit for bit, tested), at a fifth of the
    /// multiplications. The controller evaluates it every tick (`b0_mode = "decoupled"`).
    pub fn mass_matrix(&self, q: &[f64; DOF], payload: Option<&PayloadModel>) -> Matrix9 {
        let frames = self.frames(q);
        let m = self.mass_matrix_quasi(&frames.placements, payload);
        let d = [
            Some(frames.body_to_ned.transpose()),
            Some(frames.attitude.rate_transform_inverse()),
            None,
        ];
        let mut out = Matrix9::zeros();
        for (a, d_a) in d.iter().enumerate() {
            for (b, d_b) in d.iter().enumerate() {
                let block = m.fixed_view::<3, 3>(3 * a, 3 * b).into_owned();
                let left = match d_a {
                    Some(d_a) => d_a.transpose() * block,
                    None => block,
                };
                let congruent = match d_b {
                    Some(d_b) => left * d_b,
                    None => left,
                };
                out.fixed_view_mut::<3, 3>(3 * a, 3 * b)
                    .copy_from(&congruent);
            }
        }
        out
    }

    /// The input gains `(M(q)^-1)_ii` of every channel at `q` with `payload` held: how much
    /// `q_i''` answers `u_i` within the same instant, every other channel's input held. `None`
    /// when `M` is not positive definite (a non-finite `q`).
    pub fn input_gains(
        &self,
        q: &[f64; DOF],
        payload: Option<&PayloadModel>,
    ) -> Option<[f64; DOF]> {
        MassFactor::new(&self.mass_matrix(q, payload)).map(|m| m.inverse_diagonal())
    }

    /// The nominal input gains `b0_i = (M(q)^-1)_ii` at `q` with no payload (eq. 24 read on
    /// the coupled plant): the one computation of `b0` that the simulator's disturbance
    /// telemetry, the controller's fixed gains and the tools' per-task gains all use. Where
    /// `M` is not positive definite (a non-finite `q`), the paper's `1 / M_ii`.
    ///
    /// The paper takes `b_1 = 1 / a_11` (eq. 24) and lumps the other channels' accelerations
    /// into the disturbance, but those accelerations answer `u_1` within the same instant
    /// (`q'' = M^-1 (u + ...)`), so the gain an observer actually sees on channel i is
    /// `(M^-1)_ii`. For the vehicle the two differ by a few percent; for the light, strongly
    /// coupled joints 2 and 3 `(M^-1)_ii` is 4 to 5 times `1 / M_ii`, and an ADRC loop whose
    /// true gain exceeds twice its assumed `b0` goes unstable (docs/model.md, docs/results.md).
    pub fn nominal_b0(&self, q: &[f64; DOF]) -> [f64; DOF] {
        self.input_gains(q, None).unwrap_or_else(|| {
            let m = self.mass_matrix(q, None);
            std::array::from_fn(|i| 1.0 / m[(i, i)])
        })
    }
}

/// [`AuvmsModel::nominal_b0`] of the model file `params` at configuration `q`.
pub fn nominal_b0(params: &ModelParams, q: &[f64; DOF]) -> [f64; DOF] {
    AuvmsModel::new(params).nominal_b0(q)
}

/// Per channel, the largest [`AuvmsModel::nominal_b0`] of `params` over `configurations`.
pub fn largest_b0(
    params: &ModelParams,
    configurations: impl IntoIterator<Item = [f64; DOF]>,
) -> [f64; DOF] {
    let model = AuvmsModel::new(params);
    configurations.into_iter().fold([0.0; DOF], |largest, q| {
        let b0 = model.nominal_b0(&q);
        std::array::from_fn(|i| largest[i].max(b0[i]))
    })
}

/// `T^-1`: q-coordinate rates to quasi-velocities, `diag(R^T, T_Theta^-1, 1)`.
pub fn q_to_quasi(frames: &Frames) -> Matrix9 {
    let mut t_inv = Matrix9::identity();
    t_inv
        .fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&frames.body_to_ned.transpose());
    t_inv
        .fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&frames.attitude.rate_transform_inverse());
    t_inv
}

/// `T`: quasi-velocities to q-coordinate rates, `diag(R, T_Theta, 1)`.
pub fn quasi_to_q(frames: &Frames) -> Matrix9 {
    let mut t = Matrix9::identity();
    t.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&frames.body_to_ned);
    t.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&frames.attitude.rate_transform());
    t
}

/// `M = L D L^T` for the 9x9 mass matrix, `L` unit lower triangular (kept by rows) and `D`
/// diagonal (kept as reciprocals). Sizes are fixed, so the loops unroll; it replaces
/// nalgebra's generic column-oriented Cholesky, whose factor-and-solve was a fifth of a
/// simulator evaluation, and needs no square roots: the factorisation's critical path is one
/// division per column. `M` is symmetric positive definite exactly when every pivot is
/// positive.
#[derive(Debug, Clone, Copy)]
pub struct MassFactor {
    l: [[f64; DOF]; DOF],
    inv_d: [f64; DOF],
}

// Triangular factor and substitutions are index loops over rows and columns: they read best
// as the textbook's.
#[allow(clippy::needless_range_loop)]
impl MassFactor {
    /// Factors the lower triangle of `m`; `None` unless `m` is positive definite (a
    /// non-finite entry fails the pivot test too).
    #[inline]
    pub fn new(m: &Matrix9) -> Option<Self> {
        let mut l = [[0.0; DOF]; DOF];
        // `ld[i][k] = L_ik D_k`, so that each entry is one dot product.
        let mut ld = [[0.0; DOF]; DOF];
        let mut inv_d = [0.0; DOF];
        for j in 0..DOF {
            let mut d = m[(j, j)];
            for k in 0..j {
                d -= ld[j][k] * l[j][k];
            }
            if d.is_nan() || d <= 0.0 {
                return None;
            }
            let inv = 1.0 / d;
            inv_d[j] = inv;
            l[j][j] = 1.0;
            for i in j + 1..DOF {
                let mut sum = m[(i, j)];
                for k in 0..j {
                    sum -= ld[i][k] * l[j][k];
                }
                ld[i][j] = sum;
                l[i][j] = sum * inv;
            }
        }
        Some(Self { l, inv_d })
    }

    /// `M^-1 b`: `L y = b`, then `L^T x = D^-1 y`.
    #[inline]
    pub fn solve(&self, b: &Vector9) -> Vector9 {
        let mut y = [0.0; DOF];
        for i in 0..DOF {
            let mut s = b[i];
            for k in 0..i {
                s -= self.l[i][k] * y[k];
            }
            y[i] = s;
        }
        for i in 0..DOF {
            y[i] *= self.inv_d[i];
        }
        // Back substitution by columns of L^T (rows of L): contiguous updates.
        for i in (0..DOF).rev() {
            let x = y[i];
            for k in 0..i {
                y[k] -= self.l[i][k] * x;
            }
        }
        Vector9::from(y)
    }

    /// `M^-1`, row-major: one solve per unit vector.
    pub fn inverse(&self) -> [[f64; DOF]; DOF] {
        let mut inverse = [[0.0; DOF]; DOF];
        for j in 0..DOF {
            let column = self.solve(&Vector9::from_fn(|i, _| if i == j { 1.0 } else { 0.0 }));
            for i in 0..DOF {
                inverse[i][j] = column[i];
            }
        }
        inverse
    }

    /// The diagonal of `M^-1`. With `W = L^-1`, `M^-1 = W^T D^-1 W`, so
    /// `(M^-1)_jj = sum_i W_ij^2 / D_i`: one triangular inversion, no full inverse.
    #[inline]
    pub fn inverse_diagonal(&self) -> [f64; DOF] {
        // W = L^-1, unit lower triangular, by forward substitution row by row.
        let mut w = [[0.0; DOF]; DOF];
        for i in 0..DOF {
            w[i][i] = 1.0;
            for j in 0..i {
                let mut s = 0.0;
                for k in j..i {
                    s -= self.l[i][k] * w[k][j];
                }
                w[i][j] = s;
            }
        }
        let mut diagonal = [0.0; DOF];
        for (j, d) in diagonal.iter_mut().enumerate() {
            for i in j..DOF {
                *d += w[i][j] * w[i][j] * self.inv_d[i];
            }
        }
        diagonal
    }
}
