//! The one error type of the core. Bindings turn it into `ValueError` naming the argument.

use thiserror::Error;

/// What was wrong with an input.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Error {
    /// A value contains NaN or infinity.
    #[error("{arg} must be finite (contains NaN or inf)")]
    NonFinite {
        /// Name of the offending argument.
        arg: &'static str,
    },
    /// A 3x3 block is not a rotation matrix (orthonormal with determinant +1).
    #[error(
        "{arg} is not a rotation: max |R^T R - I| = {orthogonality:.3e}, det = {det:.6} \
         (tolerance {tol:.0e})"
    )]
    NotRotation {
        /// Name of the offending argument.
        arg: &'static str,
        /// Largest entry of `|R^T R - I|`.
        orthogonality: f64,
        /// Determinant of the block.
        det: f64,
        /// Tolerance applied.
        tol: f64,
    },
    /// The bottom row of a homogeneous matrix is not `[0, 0, 0, 1]`.
    #[error("{arg} must have bottom row [0, 0, 0, 1] (max deviation {deviation:.3e})")]
    NotHomogeneous {
        /// Name of the offending argument.
        arg: &'static str,
        /// Largest deviation from `[0, 0, 0, 1]`.
        deviation: f64,
    },
    /// A quaternion with (near) zero norm.
    #[error("{arg} must have non-zero norm (got {norm:.3e})")]
    ZeroNorm {
        /// Name of the offending argument.
        arg: &'static str,
        /// The norm found.
        norm: f64,
    },
    /// An input that must not be empty is.
    #[error("{arg} must not be empty")]
    Empty {
        /// Name of the offending argument.
        arg: &'static str,
    },
    /// Any other invalid value, with a message.
    #[error("{arg}: {message}")]
    Invalid {
        /// Name of the offending argument.
        arg: &'static str,
        /// What was wrong.
        message: String,
    },
}

/// Result with the core's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
