//! A Lie group written once on top of its primitives (as manif's `LieGroupBase`).
//!
//! A group supplies `exp`, `log`, `compose`, `inverse` and `identity`; the right plus and
//! minus operators every filter needs are derived here once:
//!
//! * `X (+) xi = X * Exp(xi)` (Sola et al., "A micro Lie theory", eq. 25),
//! * `Y (-) X = Log(X^-1 * Y)` (eq. 26).
//!
//! Perturbations live on the right, so a covariance is expressed in the tangent space at
//! the estimate.

/// A matrix Lie group with a vector tangent space.
pub trait LieGroup: Sized + Clone {
    /// Tangent vector type (the Lie algebra in vector form).
    type Tangent: Clone;

    /// The identity element.
    fn identity() -> Self;
    /// Exponential map from the tangent space to the group.
    fn exp(xi: &Self::Tangent) -> Self;
    /// Logarithmic map, the inverse of [`LieGroup::exp`] on its principal branch.
    fn log(&self) -> Self::Tangent;
    /// Group composition `self * other`.
    fn compose(&self, other: &Self) -> Self;
    /// Group inverse.
    fn inverse(&self) -> Self;

    /// Right plus: `self (+) xi = self * Exp(xi)`.
    fn plus(&self, xi: &Self::Tangent) -> Self {
        self.compose(&Self::exp(xi))
    }

    /// Right minus: `self (-) other = Log(other^-1 * self)`.
    fn minus(&self, other: &Self) -> Self::Tangent {
        other.between(self).log()
    }

    /// The relative element `self^-1 * other`.
    fn between(&self, other: &Self) -> Self {
        self.inverse().compose(other)
    }
}
