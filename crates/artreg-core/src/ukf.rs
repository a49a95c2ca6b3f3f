//! An unscented Kalman filter on a manifold, generic over a retraction (as ukfm's
//! `UKF(f, h, phi, phi_inv, ...)`): the filter knows the state space only through
//! `phi(x, xi)` ([`Retraction::retract`]) and `phi^-1_x(y)` ([`Retraction::lift`]).
//!
//! Paper: "ArtReg", Sec. 3.3, eq. (2) (sigma points and weights), (3)-(6) (prediction),
//! (7)-(11) (update) and Algorithm 1. Where docs/architecture.md refines the paper it is followed:
//!
//! * the cross-covariance uses the tangent sigma vectors `xi_i` (not the manifold points),
//! * the gain comes from the push-through identity, so no `n x n` innovation covariance is
//!   ever formed ([`push_through_gain`]),
//! * iterated updates use the iterated-EKF form and never count the data twice
//!   ([`iterated_update`]).

use nalgebra::{DMatrix, DVector, SMatrix, SVector};

use crate::error::{Error, Result};
use crate::lie::LieGroup;
use crate::se3::SE3;

/// A state space with a retraction `phi` and its inverse (the manifold seen by the UKF).
pub trait Retraction<const D: usize>: Clone {
    /// `phi(self, xi)`: move from `self` along the tangent vector `xi`.
    fn retract(&self, xi: &SVector<f64, D>) -> Self;
    /// `phi^-1_self(other)`: the tangent vector at `self` that reaches `other`.
    fn lift(&self, other: &Self) -> SVector<f64, D>;
}

/// SE(3) with the right plus: `phi(X, xi) = X Exp(xi)`, `phi^-1_X(Y) = Log(X^-1 Y)`.
impl Retraction<6> for SE3 {
    #[inline]
    fn retract(&self, xi: &SVector<f64, 6>) -> Self {
        self.plus(xi)
    }
    #[inline]
    fn lift(&self, other: &Self) -> SVector<f64, 6> {
        other.minus(self)
    }
}

/// A Euclidean space (the linear case, used to test the filter against closed forms).
impl<const D: usize> Retraction<D> for SVector<f64, D> {
    #[inline]
    fn retract(&self, xi: &SVector<f64, D>) -> Self {
        self + xi
    }
    #[inline]
    fn lift(&self, other: &Self) -> SVector<f64, D> {
        other - self
    }
}

/// Scaling parameters of the unscented transform (paper eq. 2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UkfParams {
    /// Spread of the sigma points (`alpha > 0`).
    pub alpha: f64,
    /// Prior knowledge of the distribution (2 is optimal for a Gaussian).
    pub beta: f64,
    /// Secondary scaling.
    pub kappa: f64,
}

impl Default for UkfParams {
    /// `alpha = 1, beta = 2, kappa = 0`: weights 0, 2 and 1/12 for `M = 6`, all non-negative.
    fn default() -> Self {
        Self {
            alpha: 1.0,
            beta: 2.0,
            kappa: 0.0,
        }
    }
}

/// Weights of the `2M + 1` sigma points (paper eq. 2).
#[derive(Debug, Clone, PartialEq)]
pub struct SigmaWeights {
    /// `lambda = alpha^2 (M + kappa) - M`.
    pub lambda: f64,
    /// Mean weights `Wm_0 .. Wm_2M`.
    pub wm: Vec<f64>,
    /// Covariance weights `Wc_0 .. Wc_2M`.
    pub wc: Vec<f64>,
}

impl SigmaWeights {
    /// Weights for a state of dimension `dim`.
    ///
    /// Parameters whose covariance weights are negative are rejected: a negative `Wc_0` (for
    /// instance ukfm's `alpha = 1e-3`, `Wc_0 ~ -1e6`) makes `P_yy` indefinite and breaks the
    /// SPD form of the push-through identity ([`push_through_gain`]).
    pub fn new(params: &UkfParams, dim: usize) -> Result<Self> {
        let UkfParams { alpha, beta, kappa } = *params;
        if !(alpha.is_finite() && beta.is_finite() && kappa.is_finite()) {
            return Err(Error::NonFinite { arg: "ukf" });
        }
        if alpha <= 0.0 {
            return Err(Error::Invalid {
                arg: "alpha",
                message: format!("must be > 0 (got {alpha})"),
            });
        }
        let m = dim as f64;
        let lambda = alpha * alpha * (m + kappa) - m;
        let scale = m + lambda;
        if !scale.is_finite() {
            // A finite but huge alpha (or kappa) overflows; say so, not "covariance" later.
            return Err(Error::Invalid {
                arg: if alpha > 1.0 { "alpha" } else { "kappa" },
                message: format!(
                    "alpha^2 (M + kappa) overflows (alpha = {alpha:e}, kappa = {kappa:e})"
                ),
            });
        }
        if scale <= 0.0 {
            return Err(Error::Invalid {
                arg: "kappa",
                message: format!("M + lambda = alpha^2 (M + kappa) must be > 0 (got {scale})"),
            });
        }
        let wi = 1.0 / (2.0 * scale);
        let wm0 = lambda / scale;
        let wc0 = wm0 + 1.0 - alpha * alpha + beta;
        if wc0 < 0.0 {
            return Err(Error::Invalid {
                arg: "alpha",
                message: format!(
                    "alpha = {alpha}, beta = {beta}, kappa = {kappa} give a negative covariance \
                     weight Wc0 = {wc0:.3e} (P_yy would be indefinite); use alpha = 1, beta = 2, kappa = 0"
                ),
            });
        }
        let n = 2 * dim + 1;
        let mut wm = vec![wi; n];
        let mut wc = vec![wi; n];
        wm[0] = wm0;
        wc[0] = wc0;
        Ok(Self { lambda, wm, wc })
    }

    /// `M + lambda`, the factor under the matrix square root.
    pub fn scale(&self) -> f64 {
        let dim = (self.wm.len() - 1) / 2;
        dim as f64 + self.lambda
    }
}

/// `(P + P^T) / 2`.
pub fn symmetrise<const D: usize>(p: &SMatrix<f64, D, D>) -> SMatrix<f64, D, D> {
    (p + p.transpose()) * 0.5
}

/// Checks that a caller's covariance is finite, symmetric (to 1e-9 relative) and positive
/// definite.
pub fn check_covariance<const D: usize>(p: &SMatrix<f64, D, D>, arg: &'static str) -> Result<()> {
    if p.iter().any(|x| !x.is_finite()) {
        return Err(Error::NonFinite { arg });
    }
    let asym = (p - p.transpose()).amax();
    if asym > 1e-9 * p.amax().max(f64::MIN_POSITIVE) {
        return Err(Error::Invalid {
            arg,
            message: format!("must be symmetric (max |P - P^T| = {asym:.3e})"),
        });
    }
    if p.cholesky().is_none() {
        return Err(Error::Invalid {
            arg,
            message: "must be positive definite".into(),
        });
    }
    Ok(())
}

/// Lower Cholesky factor of `scale * P`, after symmetrising and, when rounding has left `P`
/// barely indefinite, adding a growing jitter `eps * mean(diag P) * I` (ukfm regularises the
/// same way before every Cholesky).
pub fn regularised_cholesky<const D: usize>(
    p: &SMatrix<f64, D, D>,
    scale: f64,
) -> Result<SMatrix<f64, D, D>> {
    let base = symmetrise(p) * scale;
    if base.iter().any(|x| !x.is_finite()) {
        return Err(Error::NonFinite { arg: "covariance" });
    }
    let level = (base.trace() / D as f64).abs().max(f64::MIN_POSITIVE);
    let mut jitter = 0.0;
    for _ in 0..12 {
        let m = base + SMatrix::<f64, D, D>::identity() * jitter;
        if let Some(ch) = m.cholesky() {
            return Ok(ch.l());
        }
        jitter = if jitter == 0.0 {
            1e-12 * level
        } else {
            jitter * 10.0
        };
    }
    Err(Error::Invalid {
        arg: "covariance",
        message: "is not positive definite (even after regularisation)".into(),
    })
}

/// The `2M + 1` sigma points of `(x, P)`: tangent vectors `xi_i` and manifold points
/// `sigma_i = phi(x, xi_i)` (paper eq. 2; `xi_0 = 0`, `xi_i = +-L_i`, `L L^T = (M + lambda) P`).
#[derive(Debug, Clone)]
pub struct SigmaPoints<X, const D: usize> {
    /// Tangent vectors at the mean.
    pub xi: Vec<SVector<f64, D>>,
    /// The points on the manifold.
    pub points: Vec<X>,
}

/// Draws the sigma points of `(x, P)`.
pub fn sigma_points<X: Retraction<D>, const D: usize>(
    x: &X,
    p: &SMatrix<f64, D, D>,
    weights: &SigmaWeights,
) -> Result<SigmaPoints<X, D>> {
    let l = regularised_cholesky(p, weights.scale())?;
    let mut xi = Vec::with_capacity(2 * D + 1);
    xi.push(SVector::<f64, D>::zeros());
    for i in 0..D {
        xi.push(l.column(i).into_owned());
    }
    for i in 0..D {
        xi.push(-l.column(i).into_owned());
    }
    let points = xi.iter().map(|v| x.retract(v)).collect();
    Ok(SigmaPoints { xi, points })
}

/// Unscented prediction through a process model `f(x, w)` (paper eqs. 3-6): the mean goes
/// through `f(x, 0)`, the state sigma points give `P^s`, the noise sigma points of `Q` give
/// `P^n`, and `P- = P^s + P^n`.
///
/// For the tracker's random walk this reduces exactly to `P- = P + Q`, which the tracker uses
/// directly; this general form exists for other process models and to test that claim.
pub fn unscented_predict<X, F, const D: usize>(
    x: &X,
    p: &SMatrix<f64, D, D>,
    q: &SMatrix<f64, D, D>,
    weights: &SigmaWeights,
    f: F,
) -> Result<(X, SMatrix<f64, D, D>)>
where
    X: Retraction<D>,
    F: Fn(&X, &SVector<f64, D>) -> X,
{
    let zero = SVector::<f64, D>::zeros();
    let x_pred = f(x, &zero);
    let spread = |points: &[X]| -> SMatrix<f64, D, D> {
        let mut acc = SMatrix::<f64, D, D>::zeros();
        for (i, s) in points.iter().enumerate().skip(1) {
            let d = x_pred.lift(s);
            acc += d * d.transpose() * weights.wc[i];
        }
        acc
    };
    let state = sigma_points(x, p, weights)?;
    let moved: Vec<X> = state.points.iter().map(|s| f(s, &zero)).collect();
    let p_s = spread(&moved);
    let l_q = regularised_cholesky(q, weights.scale())?;
    let mut noisy = vec![x_pred.clone()];
    for sign in [1.0, -1.0] {
        for i in 0..D {
            noisy.push(f(x, &(l_q.column(i) * sign)));
        }
    }
    let p_n = spread(&noisy);
    Ok((x_pred, symmetrise(&(p_s + p_n))))
}

/// What the push-through identity yields for one linearisation (docs/architecture.md, "The
/// tracker").
#[derive(Debug, Clone)]
pub struct Gain<const D: usize> {
    /// `K nu`, the tangent correction.
    pub correction: SVector<f64, D>,
    /// `K P_yy K^T = Xi W A G W Xi^T`, the covariance the data remove.
    pub reduction: SMatrix<f64, D, D>,
    /// `P- - K P_yy K^T`, computed in the PSD form `Xi W^1/2 B^-1 W^1/2 Xi^T` (see source).
    pub posterior: SMatrix<f64, D, D>,
    /// Normalised innovation squared `nu^T P_yy^-1 nu`.
    pub nis: f64,
    /// The predicted measurement `y_hat` (length n; empty when the gain came from
    /// [`Innovation`] sums by [`gain_from_innovation`], which never form it).
    pub y_hat: DVector<f64>,
}

/// Everything the push-through identity needs from one linearisation, as sums over the
/// measurement (docs/architecture.md, "Never form the 3Q x 3Q matrix"): with `Z = [h_i - y_hat]`
/// (n x S), `R = diag(r)` and `nu = y - y_hat`,
/// `G = Z^T R^-1 Z` (S x S), `g = Z^T R^-1 nu` (S) and `nu^T R^-1 nu`.
///
/// Each is a sum over the rows of `Z`, so a caller can accumulate them point by point without
/// ever storing the n x S matrix (the tracker does: [`crate::tracker`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Innovation {
    /// `G = Z^T R^-1 Z`.
    pub gram: DMatrix<f64>,
    /// `g = Z^T R^-1 nu`.
    pub proj: DVector<f64>,
    /// `nu^T R^-1 nu`.
    pub nu_r_nu: f64,
    /// The length n of the measurement (for NIS / n).
    pub dim: usize,
}

/// The [`Innovation`] sums of a measurement given as the matrix `h` (one column `h(sigma_i)`
/// per sigma point, consumed: it becomes the whitened `Z`), the observation `y` and the
/// per-entry variances `r`; also returns `y_hat`.
pub fn innovation_from_matrix(
    weights: &SigmaWeights,
    mut h: DMatrix<f64>,
    y: &[f64],
    r: &[f64],
) -> (Innovation, DVector<f64>) {
    let (n, s) = h.shape();
    debug_assert_eq!(y.len(), n);
    debug_assert_eq!(r.len(), n);
    debug_assert_eq!(s, weights.wm.len());
    let y_hat = &h * DVector::from_column_slice(&weights.wm);
    let inv_sd: Vec<f64> = r.iter().map(|v| 1.0 / v.sqrt()).collect();
    let mut nu_w = DVector::<f64>::zeros(n);
    let mut nu_r_nu = 0.0;
    for row in 0..n {
        let nu = (y[row] - y_hat[row]) * inv_sd[row];
        nu_w[row] = nu;
        nu_r_nu += nu * nu;
    }
    // Whiten in place: Zw = R^-1/2 (h - y_hat 1^T), so G = Zw^T Zw and g = Zw^T R^-1/2 nu.
    for col in 0..s {
        let mut c = h.column_mut(col);
        for row in 0..n {
            c[row] = (c[row] - y_hat[row]) * inv_sd[row];
        }
    }
    let gram = h.tr_mul(&h);
    let proj = h.tr_mul(&nu_w);
    (
        Innovation {
            gram,
            proj,
            nu_r_nu,
            dim: n,
        },
        y_hat,
    )
}

/// Kalman gain terms without the `n x n` matrix `P_yy` (docs/architecture.md, "Never form the 3Q x
/// 3Q matrix"). With `Z = [h_i - y_hat]` (n x S), `R = diag(r)`, `W = diag(Wc)`:
///
/// ```text
/// G = Z^T R^-1 Z,  B = I + W^1/2 G W^1/2,  W A = W^1/2 B^-1 W^1/2,  g = Z^T R^-1 nu
/// K nu = Xi W A g,  K P_yy K^T = Xi W A G W Xi^T,  NIS = nu^T R^-1 nu - g^T W A g
/// ```
///
/// exactly equal to `K = P_xy P_yy^-1` with `P_xy = Xi W Z^T`, `P_yy = Z W Z^T + R` (paper eqs.
/// 8-10) by the push-through (Woodbury) identity. Because `W A G W = W^1/2 (I - B^-1) W^1/2`
/// and the sigma points reproduce `P- = Xi W Xi^T`, the posterior is `Xi W^1/2 B^-1 W^1/2
/// Xi^T`: positive semi-definite by construction, not by luck of rounding.
///
/// `h` holds one column per sigma point (`h_i`, length n) and is consumed (it becomes `Z`).
/// `shift = m` (length S) replaces the innovation by `nu + Z m`; [`iterated_update`] uses it
/// for the iterated-EKF term `H_j (X_j (-) X-) = Z W Xi^T (P-)^-1 (X_j (-) X-)`.
/// [`innovation_from_matrix`] then [`gain_from_innovation`].
pub fn push_through_gain<const D: usize>(
    xi: &[SVector<f64, D>],
    weights: &SigmaWeights,
    h: DMatrix<f64>,
    y: &[f64],
    r: &[f64],
    shift: Option<&DVector<f64>>,
) -> Result<Gain<D>> {
    debug_assert_eq!(h.ncols(), xi.len());
    let (terms, y_hat) = innovation_from_matrix(weights, h, y, r);
    let mut gain = gain_from_innovation(xi, weights, &terms, shift)?;
    gain.y_hat = y_hat;
    Ok(gain)
}

/// The second half of [`push_through_gain`]: the gain terms from the [`Innovation`] sums.
pub fn gain_from_innovation<const D: usize>(
    xi: &[SVector<f64, D>],
    weights: &SigmaWeights,
    terms: &Innovation,
    shift: Option<&DVector<f64>>,
) -> Result<Gain<D>> {
    let s = xi.len();
    debug_assert_eq!(terms.gram.shape(), (s, s));
    let g_mat = &terms.gram;
    let mut g_vec = terms.proj.clone();
    let mut nu_r_nu = terms.nu_r_nu;
    if let Some(m) = shift {
        // nu_eff = nu + Z m: nu^T R^-1 nu grows by 2 g^T m + m^T G m, and g by G m.
        let gm = g_mat * m;
        nu_r_nu += 2.0 * g_vec.dot(m) + m.dot(&gm);
        g_vec += gm;
    }
    let w_sqrt = DVector::from_iterator(s, weights.wc.iter().map(|w| w.sqrt()));
    let mut b = g_mat.clone();
    for i in 0..s {
        for j in 0..s {
            b[(i, j)] *= w_sqrt[i] * w_sqrt[j];
        }
        b[(i, i)] += 1.0;
    }
    if b.iter().any(|v| !v.is_finite()) {
        return Err(Error::Invalid {
            arg: "scene_points",
            message: "the update's residuals are not finite (coordinates or covariance too large)"
                .into(),
        });
    }
    let b_inv = match b.clone().cholesky() {
        Some(chol) => chol.inverse(),
        // B = I + W^1/2 G W^1/2 >= I exactly; only rounding (G huge against I: a prior far
        // wider than the measurement noise) can make it fail the factorisation. Its eigenvalues
        // are then clamped to that lower bound, which keeps B^-1 <= I and P+ <= P-.
        None => {
            let eig = nalgebra::SymmetricEigen::new(b);
            let inv = eig.eigenvalues.map(|l| 1.0 / l.max(1.0));
            &eig.eigenvectors * DMatrix::from_diagonal(&inv) * eig.eigenvectors.transpose()
        }
    };
    // W A = W^1/2 B^-1 W^1/2.
    let mut wa = b_inv.clone();
    for i in 0..s {
        for j in 0..s {
            wa[(i, j)] *= w_sqrt[i] * w_sqrt[j];
        }
    }
    let wag = &wa * &g_vec;
    let nis = nu_r_nu - g_vec.dot(&wag);
    let mut correction = SVector::<f64, D>::zeros();
    for (k, x) in xi.iter().enumerate() {
        correction += x * wag[k];
    }
    // Xi W^1/2 M W^1/2 Xi^T for M = B^-1 (posterior) and M = I - B^-1 (reduction).
    let sandwich = |m: &DMatrix<f64>| -> SMatrix<f64, D, D> {
        let mut out = SMatrix::<f64, D, D>::zeros();
        for a in 0..s {
            let wa_ = w_sqrt[a];
            if wa_ == 0.0 {
                continue;
            }
            let mut row = SVector::<f64, D>::zeros();
            for c in 0..s {
                row += xi[c] * (m[(a, c)] * w_sqrt[c]);
            }
            out += xi[a] * row.transpose() * wa_;
        }
        symmetrise(&out)
    };
    let posterior = sandwich(&b_inv);
    let i_minus = DMatrix::<f64>::identity(s, s) - &b_inv;
    let reduction = sandwich(&i_minus);
    Ok(Gain {
        correction,
        reduction,
        posterior,
        nis,
        y_hat: DVector::zeros(0),
    })
}

/// A measurement for one linearisation: one column `h(sigma_i)` per sigma point, the
/// observation `y` and its per-entry variance `r` (`R = diag(r)`).
#[derive(Debug, Clone)]
pub struct Measurement {
    /// `n x (2M + 1)` predicted measurements, column `i` for sigma point `i`.
    pub h: DMatrix<f64>,
    /// Observation, length n.
    pub y: Vec<f64>,
    /// Per-entry variance, length n, all `> 0`.
    pub r: Vec<f64>,
}

/// What [`iterated_update`] accepts as the measurement of one linearisation.
pub trait Linearisation {
    /// The [`Innovation`] sums.
    fn into_innovation(self, weights: &SigmaWeights) -> Innovation;
}

impl Linearisation for Innovation {
    fn into_innovation(self, _: &SigmaWeights) -> Innovation {
        self
    }
}

impl Linearisation for Measurement {
    fn into_innovation(self, weights: &SigmaWeights) -> Innovation {
        innovation_from_matrix(weights, self.h, &self.y, &self.r).0
    }
}

/// Result of an (iterated) update.
#[derive(Debug, Clone)]
pub struct UpdateOutcome<X, const D: usize> {
    /// Posterior mean.
    pub x: X,
    /// Posterior covariance (symmetric positive definite).
    pub p: SMatrix<f64, D, D>,
    /// NIS of the last linearisation, of the innovation `y - y_hat_j - H_j (X- (-) X_j)`
    /// (the prior innovation of that linearisation).
    pub nis: f64,
    /// Length n of the last measurement (0 when no measurement was available).
    pub dim: usize,
    /// Number of linearisations that produced a measurement.
    pub iterations: usize,
}

/// The measurement update with `iterations >= 1` re-linearisations on the same data
/// (docs/architecture.md, "Iterations").
///
/// Iteration `j` draws sigma points about the current iterate `X_j` with the prior `P-`,
/// asks `measure` for the measurement there (the tracker re-gates and re-matches), and sets
///
/// ```text
/// X_{j+1} = X- (+) (K_j (y - y_hat_j) + K_j H_j (X_j (-) X-)),   H_j = P_xy,j^T (P-)^-1
/// ```
///
/// (the iterated-EKF form; `K_j H_j = Xi W A G W Xi^T (P-)^-1`). `P+` comes once, from the
/// last iteration. On a linear model every iteration returns the one-step answer, so the data
/// are not counted twice. `measure` returns `None` when nothing is observed at an iterate:
/// the update then stops with what it has (the prior if that happens at once).
///
/// It stops early once `converged(X_j (-) X_{j+1})` holds for the step of an iteration (the
/// iterated-EKF convergence test): the next linearisation would be at the same point, so the
/// answer would not change. `|_| false` always runs `iterations`.
///
/// A measurement is either a [`Measurement`] (the matrix of the `h_i`) or its [`Innovation`]
/// sums (what the tracker accumulates point by point, never forming the n x S matrix).
pub fn iterated_update<X, M, F, C, const D: usize>(
    x_prior: &X,
    p_prior: &SMatrix<f64, D, D>,
    weights: &SigmaWeights,
    iterations: usize,
    mut converged: C,
    mut measure: F,
) -> Result<UpdateOutcome<X, D>>
where
    X: Retraction<D>,
    M: Linearisation,
    F: FnMut(&SigmaPoints<X, D>) -> Result<Option<M>>,
    C: FnMut(&SVector<f64, D>) -> bool,
{
    let l = regularised_cholesky(p_prior, 1.0)?;
    // (P-)^-1 v through the factor L L^T = P-.
    let solve_prior = |v: &SVector<f64, D>| -> SVector<f64, D> {
        let a = l.solve_lower_triangular(v).unwrap_or_else(SVector::zeros);
        l.transpose()
            .solve_upper_triangular(&a)
            .unwrap_or_else(SVector::zeros)
    };
    let mut x = x_prior.clone();
    let mut outcome = UpdateOutcome {
        x: x_prior.clone(),
        p: symmetrise(p_prior),
        nis: 0.0,
        dim: 0,
        iterations: 0,
    };
    for _ in 0..iterations.max(1) {
        let sp = sigma_points(&x, p_prior, weights)?;
        let Some(m) = measure(&sp)? else { break };
        let terms = m.into_innovation(weights);
        let n = terms.dim;
        // K_j H_j delta enters as the innovation shift m = W Xi^T (P-)^-1 delta, so the
        // correction and the NIS both use nu + H_j delta (exactly the one-step innovation on a
        // linear model).
        let delta = solve_prior(&x_prior.lift(&x));
        let shift = DVector::from_iterator(
            sp.xi.len(),
            sp.xi
                .iter()
                .zip(&weights.wc)
                .map(|(v, w)| w * v.dot(&delta)),
        );
        let gain = gain_from_innovation(&sp.xi, weights, &terms, Some(&shift))?;
        let next = x_prior.retract(&gain.correction);
        let step = x.lift(&next);
        x = next;
        outcome = UpdateOutcome {
            x: x.clone(),
            p: gain.posterior,
            nis: gain.nis,
            dim: n,
            iterations: outcome.iterations + 1,
        };
        if converged(&step) {
            break;
        }
    }
    Ok(outcome)
}
