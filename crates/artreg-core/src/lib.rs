//! artreg-core: the numerical heart of artreg, in pure Rust (no Python).
//!
//! * [`lie`], [`so3`], [`se3`]: Lie groups with right plus/minus, Jacobians and adjoints.
//! * [`ukf`]: the unscented Kalman filter on a manifold (push-through gain, iterated update).
//! * [`perception`]: the segmentation's neighbour graph (exact k nearest on a grid) and normals.
//! * [`tracker`]: the ArtReg tracker (one part, several parts, models from segments).
//!
//! Conventions (one set, everywhere): metres and radians; a pose is `world_T_object`;
//! tangent vectors are `(v, w)`, translation first; perturbations are on the right,
//! `X (+) xi = X Exp(xi)` and `Y (-) X = Log(X^-1 Y)`.

pub mod error;
pub mod lie;
pub mod nn;
pub mod perception;
pub mod se3;
pub mod so3;
pub mod tracker;
pub mod ukf;

pub use error::{Error, Result};
pub use lie::LieGroup;
pub use se3::SE3;
pub use so3::SO3;
