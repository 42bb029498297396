//! Spatial (6-D) vectors in Fossen's order: a motion vector is `[v; w]` (velocity of the frame's
//! origin, angular velocity), a force vector `[F; N]` (force, moment about the origin), both in
//! the coordinates of one body frame. Rigid transforms and inertias follow Featherstone's
//! spatial algebra with the blocks reordered accordingly.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

/// Linear part of a spatial vector.
#[inline]
pub fn lin(m: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(m[0], m[1], m[2])
}

/// Angular part of a spatial vector.
#[inline]
pub fn ang(m: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(m[3], m[4], m[5])
}

/// `[l; a]`.
#[inline]
pub fn join(l: &Vector3<f64>, a: &Vector3<f64>) -> Vector6<f64> {
    Vector6::new(l[0], l[1], l[2], a[0], a[1], a[2])
}

/// The cross-product matrix, `skew(a) b = a x b`.
#[inline]
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a[2], a[1], a[2], 0.0, -a[0], -a[1], a[0], 0.0)
}

/// Motion cross product `m1 x m2 = [w1 x v2 + v1 x w2; w1 x w2]`: the rate of change of
/// motion vector `m2` carried by a frame moving with `m1`.
#[inline]
pub fn cross_motion(m1: &Vector6<f64>, m2: &Vector6<f64>) -> Vector6<f64> {
    let (v1, w1, v2, w2) = (lin(m1), ang(m1), lin(m2), ang(m2));
    join(&(w1.cross(&v2) + v1.cross(&w2)), &w1.cross(&w2))
}

/// Force cross product `m x* f = [w x F; w x N + v x F]`; `v x* (I v)` is the Coriolis and
/// centripetal force `C(v) v` of Fossen's `M v' + C(v) v = tau`.
#[inline]
pub fn cross_force(m: &Vector6<f64>, f: &Vector6<f64>) -> Vector6<f64> {
    let (v, w, force, moment) = (lin(m), ang(m), lin(f), ang(f));
    join(&w.cross(&force), &(w.cross(&moment) + v.cross(&force)))
}

/// Spatial inertia about a frame's origin of a body with mass `mass`, centre of mass `com`
/// and rotational inertia `inertia_com` about the centre of mass (Fossen eq. 3.44):
/// `[[m 1, -m S(c)], [m S(c), I_c - m S(c)^2]]`.
#[inline]
pub fn rigid_inertia(mass: f64, com: &Vector3<f64>, inertia_com: &Matrix3<f64>) -> Matrix6<f64> {
    let s = skew(com);
    let mut m = Matrix6::zeros();
    m.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(Matrix3::identity() * mass));
    m.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-mass * s));
    m.fixed_view_mut::<3, 3>(3, 0).copy_from(&(mass * s));
    m.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(inertia_com - mass * s * s));
    m
}

/// Where a child frame sits in its parent: origin at `position` (parent coordinates),
/// `rotation` takes child-frame vectors to parent-frame vectors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    pub rotation: Matrix3<f64>,
    pub position: Vector3<f64>,
}

impl Placement {
    #[inline]
    pub fn identity() -> Self {
        Self {
            rotation: Matrix3::identity(),
            position: Vector3::zeros(),
        }
    }

    /// A parent's motion vector in child coordinates (at the child's origin).
    #[inline]
    pub fn motion_to_child(&self, m: &Vector6<f64>) -> Vector6<f64> {
        let rt = self.rotation.transpose();
        let w = ang(m);
        join(&(rt * (lin(m) + w.cross(&self.position))), &(rt * w))
    }

    /// A child's force vector in parent coordinates (moment about the parent's origin).
    #[inline]
    pub fn force_to_parent(&self, f: &Vector6<f64>) -> Vector6<f64> {
        let force = self.rotation * lin(f);
        join(
            &force,
            &(self.rotation * ang(f) + self.position.cross(&force)),
        )
    }

    /// The matrix of [`Self::motion_to_child`].
    #[inline]
    pub fn motion_matrix(&self) -> Matrix6<f64> {
        let rt = self.rotation.transpose();
        let mut x = Matrix6::zeros();
        x.fixed_view_mut::<3, 3>(0, 0).copy_from(&rt);
        x.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(-rt * skew(&self.position)));
        x.fixed_view_mut::<3, 3>(3, 3).copy_from(&rt);
        x
    }

    /// A child-frame inertia (rigid or added) expressed in the parent frame, `X^T I X`
    /// with `X` = [`Self::motion_matrix`], worked in 3x3 blocks: with `I = [[A, B], [B^T, C]]`
    /// rotated into parent axes (`A' = E A E^T`, ...) and `S = skew(p)`, `D = B' - A' S`, the
    /// result is `[[A', D], [D^T, C' + S D - B'^T S]]`.
    ///
    /// `inertia` must be symmetric, as every spatial inertia is: `A'` and the lower-right
    /// block are then symmetric, only their upper triangles are computed, and the products
    /// with `S` are cross products. This is the composite-rigid-body pass's inner step, three
    /// times per evaluation.
    #[inline]
    pub fn inertia_to_parent(&self, inertia: &Matrix6<f64>) -> Matrix6<f64> {
        let e = &self.rotation;
        let block =
            |r: usize, c: usize| -> Matrix3<f64> { inertia.fixed_view::<3, 3>(r, c).into_owned() };
        let a = rotate_symmetric(e, &block(0, 0));
        let b = e * block(0, 3) * e.transpose();
        let c = rotate_symmetric(e, &block(3, 3));
        let p = &self.position;
        // Row i of M S is row_i(M) x p; column j of S M is p x column_j(M).
        let d = b - rows_cross(&a, p);
        let s_d = Matrix3::from_columns(&[
            p.cross(&d.column(0)),
            p.cross(&d.column(1)),
            p.cross(&d.column(2)),
        ]);
        // B'^T S: row i is column_i(B') x p.
        let bt_s = Matrix3::from_rows(&[
            b.column(0).cross(p).transpose(),
            b.column(1).cross(p).transpose(),
            b.column(2).cross(p).transpose(),
        ]);
        let lower = symmetric_from_upper(&(c + s_d - bt_s));
        let mut out = Matrix6::zeros();
        out.fixed_view_mut::<3, 3>(0, 0).copy_from(&a);
        out.fixed_view_mut::<3, 3>(0, 3).copy_from(&d);
        out.fixed_view_mut::<3, 3>(3, 0).copy_from(&d.transpose());
        out.fixed_view_mut::<3, 3>(3, 3).copy_from(&lower);
        out
    }

    /// The child's placement composed onto this one: `self` places frame B in A, `child`
    /// places C in B; the result places C in A.
    #[inline]
    pub fn then(&self, child: &Placement) -> Placement {
        Placement {
            rotation: self.rotation * child.rotation,
            position: self.position + self.rotation * child.position,
        }
    }
}

/// `E A E^T` for a symmetric `A`: `E A` in full, then only the upper triangle of the
/// product with `E^T`, mirrored.
#[inline(always)]
fn rotate_symmetric(e: &Matrix3<f64>, a: &Matrix3<f64>) -> Matrix3<f64> {
    let ea = e * a;
    let entry = |i: usize, j: usize| {
        ea[(i, 0)] * e[(j, 0)] + ea[(i, 1)] * e[(j, 1)] + ea[(i, 2)] * e[(j, 2)]
    };
    let (m00, m01, m02) = (entry(0, 0), entry(0, 1), entry(0, 2));
    let (m11, m12, m22) = (entry(1, 1), entry(1, 2), entry(2, 2));
    Matrix3::new(m00, m01, m02, m01, m11, m12, m02, m12, m22)
}

/// `M S(p)`: each row of `M` crossed with `p`.
#[inline(always)]
fn rows_cross(m: &Matrix3<f64>, p: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::from_rows(&[
        m.row(0).transpose().cross(p).transpose(),
        m.row(1).transpose().cross(p).transpose(),
        m.row(2).transpose().cross(p).transpose(),
    ])
}

/// The symmetric matrix with the upper triangle of `m`.
#[inline(always)]
fn symmetric_from_upper(m: &Matrix3<f64>) -> Matrix3<f64> {
    Matrix3::new(
        m[(0, 0)],
        m[(0, 1)],
        m[(0, 2)],
        m[(0, 1)],
        m[(1, 1)],
        m[(1, 2)],
        m[(0, 2)],
        m[(1, 2)],
        m[(2, 2)],
    )
}

/// Rotation about x by `angle`.
#[inline]
pub fn rot_x(angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

/// Rotation about z by `angle`.
#[inline]
pub fn rot_z(angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}
