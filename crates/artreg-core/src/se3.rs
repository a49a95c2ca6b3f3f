//! The rigid-motion group SE(3), on nalgebra.
//!
//! Tangent vectors are `xi = (v, w)`: translation part first, rotation second (as manif and
//! Sophus). Equations cite Sola et al., "A micro Lie theory" (arXiv:1812.01537), and Barfoot,
//! "State Estimation for Robotics" (2017), sec. 7.1.

use nalgebra::{Matrix3, Matrix4, Matrix6, Vector3, Vector6};

use crate::error::{Error, Result};
use crate::lie::LieGroup;
use crate::so3::{self, hat, SMALL_ANGLE, SO3};

/// Largest deviation of a homogeneous matrix's bottom row from `[0, 0, 0, 1]` that is accepted.
pub const HOMOGENEOUS_TOLERANCE: f64 = 1e-6;

/// A rigid motion `T = [R t; 0 1]`, mapping frame-B points into frame A (`a_T_b`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SE3 {
    rotation: SO3,
    translation: Vector3<f64>,
}

/// Split a tangent vector into its translation and rotation parts.
#[inline]
fn split(xi: &Vector6<f64>) -> (Vector3<f64>, Vector3<f64>) {
    (xi.fixed_rows::<3>(0).into(), xi.fixed_rows::<3>(3).into())
}

/// Assemble a 6x6 matrix from its four 3x3 blocks `[a b; c d]`.
fn blocks(a: &Matrix3<f64>, b: &Matrix3<f64>, c: &Matrix3<f64>, d: &Matrix3<f64>) -> Matrix6<f64> {
    let mut m = Matrix6::zeros();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(a);
    m.fixed_view_mut::<3, 3>(0, 3).copy_from(b);
    m.fixed_view_mut::<3, 3>(3, 0).copy_from(c);
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(d);
    m
}

impl SE3 {
    /// A rigid motion from its rotation and translation.
    #[inline]
    pub fn new(rotation: SO3, translation: Vector3<f64>) -> Self {
        Self {
            rotation,
            translation,
        }
    }

    /// A pure translation.
    pub fn from_translation(translation: Vector3<f64>) -> Self {
        Self::new(SO3::identity(), translation)
    }

    /// From a homogeneous 4x4 matrix, checked: finite, bottom row `[0, 0, 0, 1]` within
    /// [`HOMOGENEOUS_TOLERANCE`], rotation block as [`SO3::from_matrix`] requires.
    pub fn from_matrix(m: &Matrix4<f64>, arg: &'static str) -> Result<Self> {
        if m.iter().any(|x| !x.is_finite()) {
            return Err(Error::NonFinite { arg });
        }
        let deviation =
            (m.fixed_view::<1, 4>(3, 0) - nalgebra::RowVector4::new(0.0, 0.0, 0.0, 1.0)).amax();
        if deviation > HOMOGENEOUS_TOLERANCE {
            return Err(Error::NotHomogeneous { arg, deviation });
        }
        let rotation = SO3::from_matrix(m.fixed_view::<3, 3>(0, 0).into(), arg)?;
        Ok(Self::new(rotation, m.fixed_view::<3, 1>(0, 3).into()))
    }

    /// The homogeneous 4x4 matrix.
    pub fn to_matrix(&self) -> Matrix4<f64> {
        let mut m = Matrix4::identity();
        m.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(self.rotation.matrix());
        m.fixed_view_mut::<3, 1>(0, 3).copy_from(&self.translation);
        m
    }

    /// The rotation part.
    #[inline]
    pub fn rotation(&self) -> &SO3 {
        &self.rotation
    }

    /// The translation part.
    #[inline]
    pub fn translation(&self) -> &Vector3<f64> {
        &self.translation
    }

    /// Acts on a point: `R p + t`.
    #[inline]
    pub fn act(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation.matrix() * p + self.translation
    }

    /// Acts on many points; `out` and `points` must have the same length.
    pub fn act_many(&self, points: &[[f64; 3]], out: &mut [[f64; 3]]) {
        debug_assert_eq!(points.len(), out.len());
        let r = self.rotation.matrix();
        let t = &self.translation;
        for (o, p) in out.iter_mut().zip(points) {
            let q = r * Vector3::new(p[0], p[1], p[2]) + t;
            *o = [q.x, q.y, q.z];
        }
    }

    /// Adjoint `Ad_T = [R  [t]R; 0  R]`, so that `T Exp(xi) = Exp(Ad_T xi) T` (Sola eq. 164).
    pub fn adjoint(&self) -> Matrix6<f64> {
        let r = self.rotation.matrix();
        blocks(r, &(hat(&self.translation) * r), &Matrix3::zeros(), r)
    }
}

impl LieGroup for SE3 {
    type Tangent = Vector6<f64>;

    fn identity() -> Self {
        Self::new(SO3::identity(), Vector3::zeros())
    }

    /// `Exp(v, w) = [Exp(w)  J_l(w) v; 0 1]` (Sola eq. 172).
    fn exp(xi: &Vector6<f64>) -> Self {
        let (v, w) = split(xi);
        Self::new(SO3::exp(&w), so3::left_jacobian(&w) * v)
    }

    /// `Log(T) = (J_l^-1(w) t, w)` with `w = Log(R)` (Sola eq. 173).
    fn log(&self) -> Vector6<f64> {
        let w = self.rotation.log();
        let v = so3::left_jacobian_inverse(&w) * self.translation;
        Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z)
    }

    fn compose(&self, other: &Self) -> Self {
        Self::new(
            self.rotation.compose(&other.rotation),
            self.rotation.act(&other.translation) + self.translation,
        )
    }

    fn inverse(&self) -> Self {
        let r_inv = self.rotation.inverse();
        Self::new(r_inv, -r_inv.act(&self.translation))
    }
}

/// The coupling block `Q(v, w)` of the SE(3) left Jacobian (Barfoot eq. 7.86b, Sola eq. 180).
fn q_block(v: &Vector3<f64>, w: &Vector3<f64>) -> Matrix3<f64> {
    let theta = w.norm();
    let t2 = theta * theta;
    // c1 = (t - sin t)/t^3, c2 = (t^2 + 2 cos t - 2)/(2 t^4), c3 = (2t - 3 sin t + t cos t)/(2 t^5).
    let (c1, c2, c3) = if theta < SMALL_ANGLE {
        (
            1.0 / 6.0 - t2 / 120.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0)),
            1.0 / 24.0 - t2 / 720.0 * (1.0 - t2 / 56.0 * (1.0 - t2 / 90.0)),
            1.0 / 120.0 - t2 / 2520.0 * (1.0 - t2 / 48.0 * (1.0 - t2 / 82.5)),
        )
    } else {
        let (s, c) = theta.sin_cos();
        (
            (theta - s) / (t2 * theta),
            (t2 + 2.0 * c - 2.0) / (2.0 * t2 * t2),
            (2.0 * theta - 3.0 * s + theta * c) / (2.0 * t2 * t2 * theta),
        )
    };
    let vx = hat(v);
    let wx = hat(w);
    let wv = wx * vx;
    let vw = vx * wx;
    let wvw = wv * wx;
    vx * 0.5
        + (wv + vw + wvw) * c1
        + (wx * wv + vw * wx - wvw * 3.0) * c2
        + (wvw * wx + wx * wvw) * c3
}

/// Left Jacobian of SE(3): `Exp(xi + d) ~ Exp(J_l(xi) d) Exp(xi)` (Sola eq. 179).
pub fn left_jacobian(xi: &Vector6<f64>) -> Matrix6<f64> {
    let (v, w) = split(xi);
    let j = so3::left_jacobian(&w);
    blocks(&j, &q_block(&v, &w), &Matrix3::zeros(), &j)
}

/// Right Jacobian of SE(3): `Exp(xi + d) ~ Exp(xi) Exp(J_r(xi) d)`; `J_r(xi) = J_l(-xi)`.
pub fn right_jacobian(xi: &Vector6<f64>) -> Matrix6<f64> {
    left_jacobian(&-xi)
}

/// Inverse of the left Jacobian in closed form: `[J^-1  -J^-1 Q J^-1; 0  J^-1]`.
pub fn left_jacobian_inverse(xi: &Vector6<f64>) -> Matrix6<f64> {
    let (v, w) = split(xi);
    let j_inv = so3::left_jacobian_inverse(&w);
    let coupling = -j_inv * q_block(&v, &w) * j_inv;
    blocks(&j_inv, &coupling, &Matrix3::zeros(), &j_inv)
}

/// Inverse of the right Jacobian: `J_r^-1(xi) = J_l^-1(-xi)`.
pub fn right_jacobian_inverse(xi: &Vector6<f64>) -> Matrix6<f64> {
    left_jacobian_inverse(&-xi)
}
