//! The rotation group SO(3), on nalgebra.
//!
//! Formulas follow Sola, Deray and Atchuthan, "A micro Lie theory for state estimation in
//! robotics" (2018, arXiv:1812.01537), cited below as "Sola eq. N". Every closed form that
//! cancels near theta = 0 switches to its Taylor series below [`SMALL_ANGLE`]; the logarithm
//! goes through a unit quaternion (Shepperd's method), which stays accurate up to theta = pi.

use nalgebra::{Matrix3, Vector3};

use crate::error::{Error, Result};
use crate::lie::LieGroup;

/// Below this rotation angle (rad) the trigonometric coefficients use their Taylor series.
///
/// At 0.1 rad the series truncated after the theta^6 term is exact to ~1e-17 and the closed
/// forms have lost no more than ~1e-10 relative to cancellation, so either side is safe.
pub const SMALL_ANGLE: f64 = 0.1;

/// Largest entry of `|R^T R - I|` accepted for a rotation matrix given by a caller.
pub const ROTATION_TOLERANCE: f64 = 1e-6;

/// `hat(w)`: the skew-symmetric matrix with `hat(w) x = w x x` (Sola eq. 9).
#[inline]
pub fn hat(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
}

/// `vee(W)`: the inverse of [`hat`], reading the three off-diagonal entries.
#[inline]
pub fn vee(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(m[(2, 1)], m[(0, 2)], m[(1, 0)])
}

/// Trigonometric coefficients of the SO(3) exponential and its Jacobians at angle theta.
///
/// `a = sin t / t`, `b = (1 - cos t) / t^2`, `c = (t - sin t) / t^3`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Coefficients {
    pub a: f64,
    pub b: f64,
    pub c: f64,
}

impl Coefficients {
    pub(crate) fn new(theta: f64) -> Self {
        let t2 = theta * theta;
        if theta < SMALL_ANGLE {
            Self {
                a: 1.0 - t2 / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0)),
                b: 0.5 - t2 / 24.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0)),
                c: 1.0 / 6.0 - t2 / 120.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0)),
            }
        } else {
            let (s, co) = theta.sin_cos();
            Self {
                a: s / theta,
                b: (1.0 - co) / t2,
                c: (theta - s) / (t2 * theta),
            }
        }
    }
}

/// A rotation, stored as its orthonormal 3x3 matrix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SO3 {
    matrix: Matrix3<f64>,
}

impl SO3 {
    /// Wraps a matrix the caller guarantees to be a rotation (no check).
    #[inline]
    pub fn from_matrix_unchecked(matrix: Matrix3<f64>) -> Self {
        Self { matrix }
    }

    /// Wraps a rotation matrix after checking it: finite, `max |R^T R - I| <=`
    /// [`ROTATION_TOLERANCE`] and `det R > 0`. The matrix is used as given (not re-orthonormalised).
    pub fn from_matrix(matrix: Matrix3<f64>, arg: &'static str) -> Result<Self> {
        if matrix.iter().any(|x| !x.is_finite()) {
            return Err(Error::NonFinite { arg });
        }
        let orthogonality = (matrix.transpose() * matrix - Matrix3::identity()).amax();
        let det = matrix.determinant();
        if orthogonality > ROTATION_TOLERANCE || det <= 0.0 {
            return Err(Error::NotRotation {
                arg,
                orthogonality,
                det,
                tol: ROTATION_TOLERANCE,
            });
        }
        Ok(Self { matrix })
    }

    /// The rotation matrix.
    #[inline]
    pub fn matrix(&self) -> &Matrix3<f64> {
        &self.matrix
    }

    /// Rotation from a quaternion `[x, y, z, w]` (scalar last, as SciPy and pybullet).
    /// Any non-zero norm is accepted and normalised; a norm below 1e-12 is an error.
    pub fn from_quaternion(q: [f64; 4], arg: &'static str) -> Result<Self> {
        if q.iter().any(|x| !x.is_finite()) {
            return Err(Error::NonFinite { arg });
        }
        // Scaled by the largest entry first, so the squares cannot overflow (1e200) or
        // underflow: the normalised quaternion is right for any finite input.
        let big = q.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        // r = |q| / big is in [1, 2]; |q| itself may overflow, and is only compared.
        let r = if big > 0.0 {
            q.iter().map(|x| (x / big) * (x / big)).sum::<f64>().sqrt()
        } else {
            1.0
        };
        let norm = big * r;
        if norm < 1e-12 {
            return Err(Error::ZeroNorm { arg, norm });
        }
        let [x, y, z, w] = q.map(|c| c / big / r);
        let m = Matrix3::new(
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - z * w),
            2.0 * (x * z + y * w),
            2.0 * (x * y + z * w),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - x * w),
            2.0 * (x * z - y * w),
            2.0 * (y * z + x * w),
            1.0 - 2.0 * (x * x + y * y),
        );
        Ok(Self { matrix: m })
    }

    /// The unit quaternion `[x, y, z, w]` of this rotation, with `w >= 0`.
    ///
    /// Shepperd's method: divide by the largest of the four diagonal combinations, so the
    /// result is accurate for every rotation, including half turns.
    pub fn to_quaternion(&self) -> [f64; 4] {
        let r = &self.matrix;
        let trace = r[(0, 0)] + r[(1, 1)] + r[(2, 2)];
        let q = if trace > 0.0 {
            let s = 2.0 * (trace + 1.0).sqrt();
            [
                (r[(2, 1)] - r[(1, 2)]) / s,
                (r[(0, 2)] - r[(2, 0)]) / s,
                (r[(1, 0)] - r[(0, 1)]) / s,
                0.25 * s,
            ]
        } else if r[(0, 0)] >= r[(1, 1)] && r[(0, 0)] >= r[(2, 2)] {
            let s = 2.0 * (1.0 + r[(0, 0)] - r[(1, 1)] - r[(2, 2)]).sqrt();
            [
                0.25 * s,
                (r[(0, 1)] + r[(1, 0)]) / s,
                (r[(0, 2)] + r[(2, 0)]) / s,
                (r[(2, 1)] - r[(1, 2)]) / s,
            ]
        } else if r[(1, 1)] >= r[(2, 2)] {
            let s = 2.0 * (1.0 + r[(1, 1)] - r[(0, 0)] - r[(2, 2)]).sqrt();
            [
                (r[(0, 1)] + r[(1, 0)]) / s,
                0.25 * s,
                (r[(1, 2)] + r[(2, 1)]) / s,
                (r[(0, 2)] - r[(2, 0)]) / s,
            ]
        } else {
            let s = 2.0 * (1.0 + r[(2, 2)] - r[(0, 0)] - r[(1, 1)]).sqrt();
            [
                (r[(0, 2)] + r[(2, 0)]) / s,
                (r[(1, 2)] + r[(2, 1)]) / s,
                0.25 * s,
                (r[(1, 0)] - r[(0, 1)]) / s,
            ]
        };
        let norm = q.iter().map(|x| x * x).sum::<f64>().sqrt();
        let sign = if q[3] < 0.0 { -1.0 } else { 1.0 };
        q.map(|c| sign * c / norm)
    }

    /// Acts on a point: `R p`.
    #[inline]
    pub fn act(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.matrix * p
    }
}

impl LieGroup for SO3 {
    type Tangent = Vector3<f64>;

    fn identity() -> Self {
        Self {
            matrix: Matrix3::identity(),
        }
    }

    /// Rodrigues' formula, `R = I + sin t / t [w] + (1 - cos t) / t^2 [w]^2` (Sola eq. 77).
    fn exp(w: &Vector3<f64>) -> Self {
        let k = Coefficients::new(w.norm());
        let wx = hat(w);
        Self {
            matrix: Matrix3::identity() + wx * k.a + wx * wx * k.b,
        }
    }

    /// Through the unit quaternion `q = (v, w)`: `theta = 2 atan2(|v|, w)`, `phi = theta v / |v|`
    /// (Sola eq. 105), with `w >= 0` so that `theta` is in `[0, pi]`.
    fn log(&self) -> Vector3<f64> {
        let [x, y, z, w] = self.to_quaternion();
        let v = Vector3::new(x, y, z);
        let n = v.norm();
        if n < 1e-6 {
            // 2 atan(n / w) / n = (2 / w) (1 - n^2 / (3 w^2)) + O(n^4); w ~ 1 here.
            v * (2.0 / w * (1.0 - n * n / (3.0 * w * w)))
        } else {
            v * (2.0 * n.atan2(w) / n)
        }
    }

    fn compose(&self, other: &Self) -> Self {
        Self {
            matrix: self.matrix * other.matrix,
        }
    }

    fn inverse(&self) -> Self {
        Self {
            matrix: self.matrix.transpose(),
        }
    }
}

/// Left Jacobian of SO(3), `J_l(w) = I + (1 - cos t)/t^2 [w] + (t - sin t)/t^3 [w]^2` (Sola eq. 145).
pub fn left_jacobian(w: &Vector3<f64>) -> Matrix3<f64> {
    let k = Coefficients::new(w.norm());
    let wx = hat(w);
    Matrix3::identity() + wx * k.b + wx * wx * k.c
}

/// Right Jacobian of SO(3), `J_r(w) = J_l(-w)` (Sola eq. 143).
pub fn right_jacobian(w: &Vector3<f64>) -> Matrix3<f64> {
    left_jacobian(&-w)
}

/// Inverse left Jacobian, `I - [w]/2 + (1/t^2 - (1 + cos t)/(2 t sin t)) [w]^2` (Sola eq. 146).
///
/// The coefficient is written as `1/t^2 - cot(t/2)/(2t)`, finite up to (not at) `t = 2 pi`.
pub fn left_jacobian_inverse(w: &Vector3<f64>) -> Matrix3<f64> {
    let theta = w.norm();
    let t2 = theta * theta;
    let d = if theta < SMALL_ANGLE {
        1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0 + t2 * t2 * t2 / 1_209_600.0
    } else {
        1.0 / t2 - 1.0 / ((0.5 * theta).tan() * 2.0 * theta)
    };
    let wx = hat(w);
    Matrix3::identity() - wx * 0.5 + wx * wx * d
}

/// Inverse right Jacobian, `J_r^-1(w) = J_l^-1(-w)`.
pub fn right_jacobian_inverse(w: &Vector3<f64>) -> Matrix3<f64> {
    left_jacobian_inverse(&-w)
}
