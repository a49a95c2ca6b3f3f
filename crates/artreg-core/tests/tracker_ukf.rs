//! The filter math against independent truths: the naive `3Q x 3Q` solve, the closed-form
//! linear Kalman filter, and the exact covariance of a random walk.

mod tracker_support;

use artreg_core::lie::LieGroup;
use artreg_core::ukf::{
    iterated_update, push_through_gain, sigma_points, unscented_predict, Measurement, Retraction,
    SigmaWeights, UkfParams,
};
use artreg_core::SE3;
use nalgebra::{DMatrix, DVector, Matrix6, SMatrix, SVector, Vector6};
use tracker_support::Rng;

/// Never converged: every update runs its full count of iterations.
fn never<const D: usize>(_: &SVector<f64, D>) -> bool {
    false
}

fn random_spd(rng: &mut Rng, scale: f64) -> Matrix6<f64> {
    let a = Matrix6::from_fn(|_, _| rng.normal());
    (a * a.transpose() + Matrix6::identity() * 0.1) * scale
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

fn rel_mat<const R: usize, const C: usize>(a: &SMatrix<f64, R, C>, b: &SMatrix<f64, R, C>) -> f64 {
    (a - b).norm() / b.norm().max(1e-300)
}

/// Push-through gain, covariance and NIS equal the naive `P_xy P_yy^-1` with the full
/// `n x n` `P_yy` (paper eqs. 8-10), for nonlinear measurements of SE(3) sigma points.
#[test]
fn push_through_equals_naive_solve() {
    let w = SigmaWeights::new(&UkfParams::default(), 6).unwrap();
    for (seed, q) in [(1u64, 1usize), (2, 17), (3, 80), (4, 200)] {
        let mut rng = Rng(seed);
        let x = SE3::exp(&rng.tangent(0.3, 0.5));
        let p = random_spd(&mut rng, 1e-4);
        let sp = sigma_points(&x, &p, &w).unwrap();
        let model: Vec<_> = (0..q).map(|_| rng.tangent(0.1, 0.0)).collect();
        let n = 3 * q;
        // h_i = sigma_i p_j: a genuinely nonlinear function of the sigma point.
        let h = DMatrix::from_fn(n, 13, |row, col| {
            let m = &model[row / 3];
            let p3 = sp.points[col].act(&nalgebra::Vector3::new(m[0], m[1], m[2]));
            p3[row % 3]
        });
        let truth = x.plus(&rng.tangent(0.01, 0.02));
        let y: Vec<f64> = (0..n)
            .map(|row| {
                let m = &model[row / 3];
                truth.act(&nalgebra::Vector3::new(m[0], m[1], m[2]))[row % 3] + 1e-3 * rng.normal()
            })
            .collect();
        let r: Vec<f64> = (0..n).map(|_| rng.uniform(0.5e-6, 4e-6)).collect();

        let gain = push_through_gain(&sp.xi, &w, h.clone(), &y, &r, None).unwrap();

        let wm = DVector::from_column_slice(&w.wm);
        let y_hat = &h * &wm;
        let mut z = h.clone();
        for mut c in z.column_iter_mut() {
            c -= &y_hat;
        }
        let wc = DMatrix::from_diagonal(&DVector::from_column_slice(&w.wc));
        let p_yy =
            &z * &wc * z.transpose() + DMatrix::from_diagonal(&DVector::from_column_slice(&r));
        let xi = DMatrix::from_fn(6, 13, |i, j| sp.xi[j][i]);
        let p_xy = &xi * &wc * z.transpose();
        let p_yy_inv = p_yy.clone().cholesky().unwrap().inverse();
        let k = &p_xy * &p_yy_inv;
        let nu = DVector::from_column_slice(&y) - &y_hat;
        let k_nu: Vector6<f64> = SVector::from_iterator((&k * &nu).iter().copied());
        let kpk = &k * &p_yy * k.transpose();
        let kpk6 = Matrix6::from_fn(|i, j| kpk[(i, j)]);
        let nis = (nu.transpose() * &p_yy_inv * &nu)[(0, 0)];

        assert!(
            rel_mat(&gain.correction, &k_nu) < 1e-9,
            "q={q}: K nu {}",
            rel_mat(&gain.correction, &k_nu)
        );
        assert!(rel_mat(&gain.reduction, &kpk6) < 1e-9, "q={q}: K Pyy K^T");
        // P+ = P- - K P_yy K^T cancels in the naive form: compare relative to the size of P-.
        let p_err = (gain.posterior - (p - kpk6)).norm() / p.norm();
        assert!(p_err < 1e-9, "q={q}: P+ {p_err:.3e}");
        assert!(
            rel(gain.nis, nis) < 1e-9,
            "q={q}: NIS {} vs {}",
            gain.nis,
            nis
        );
        assert!((gain.y_hat - y_hat).amax() < 1e-12);
    }
}

/// A linear measurement `y = H x + e`: n iterations give exactly the one-step answer, and both
/// equal the closed-form Kalman update (so iterating does not count the data twice).
#[test]
fn iterations_on_a_linear_model_equal_one_step_and_closed_form() {
    let w = SigmaWeights::new(&UkfParams::default(), 6).unwrap();
    let mut rng = Rng(11);
    let n = 9;
    let hm = DMatrix::from_fn(n, 6, |_, _| rng.normal());
    let x0: SVector<f64, 6> = rng.tangent(1.0, 1.0);
    let p0 = random_spd(&mut rng, 0.5);
    let y: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
    let r: Vec<f64> = (0..n).map(|_| rng.uniform(0.1, 1.0)).collect();
    let measure = |sp: &artreg_core::ukf::SigmaPoints<SVector<f64, 6>, 6>| {
        let h = DMatrix::from_fn(n, 13, |row, col| (hm.row(row) * sp.points[col])[(0, 0)]);
        Ok(Some(Measurement {
            h,
            y: y.clone(),
            r: r.clone(),
        }))
    };
    let one = iterated_update(&x0, &p0, &w, 1, never, measure).unwrap();

    let p0d = DMatrix::from_fn(6, 6, |i, j| p0[(i, j)]);
    let s = &hm * &p0d * hm.transpose() + DMatrix::from_diagonal(&DVector::from_column_slice(&r));
    let k = &p0d * hm.transpose() * s.clone().try_inverse().unwrap();
    let x0d = DVector::from_column_slice(x0.as_slice());
    let x_kf = &x0d + &k * (DVector::from_column_slice(&y) - &hm * &x0d);
    let p_kf = &p0d - &k * &s * k.transpose();
    let x_kf6: SVector<f64, 6> = SVector::from_iterator(x_kf.iter().copied());
    let p_kf6 = Matrix6::from_fn(|i, j| p_kf[(i, j)]);
    assert!(rel_mat(&one.x, &x_kf6) < 1e-10, "{} vs {}", one.x, x_kf6);
    assert!(rel_mat(&one.p, &p_kf6) < 1e-10);

    for iters in [2, 3, 7] {
        let many = iterated_update(&x0, &p0, &w, iters, never, measure).unwrap();
        assert_eq!(many.iterations, iters);
        assert!(
            rel_mat(&many.x, &one.x) < 1e-10,
            "{iters} iterations moved the estimate"
        );
        assert!(
            rel_mat(&many.p, &one.p) < 1e-10,
            "{iters} iterations changed P+"
        );
        assert!(rel(many.nis, one.nis) < 1e-8);
    }
    // The second iteration's step is zero (up to rounding) on a linear model, so a convergence
    // test stops there, with the same answer, whatever the count allowed.
    let tiny = |step: &SVector<f64, 6>| step.norm() < 1e-9;
    let early = iterated_update(&x0, &p0, &w, 7, tiny, measure).unwrap();
    assert_eq!(early.iterations, 2);
    assert!(rel_mat(&early.x, &one.x) < 1e-10);
    assert!(rel_mat(&early.p, &one.p) < 1e-10);
}

/// On a nonlinear model (`y = exp(x) + e` per coordinate) iterating moves the estimate
/// towards the MAP estimate, found here by golden-section search (so the test above can fail).
/// The prior spread is kept small against the curvature: the sigma points about each iterate
/// use the prior `P-`, and with a wide spread that statistical linearisation is biased.
#[test]
fn iterations_approach_the_map_on_a_nonlinear_model() {
    let w = SigmaWeights::new(&UkfParams::default(), 6).unwrap();
    let x0: SVector<f64, 6> = SVector::zeros();
    let (p, rv, target) = (0.02, 1e-4, 0.6_f64.exp());
    let p0 = Matrix6::identity() * p;
    let measure = |sp: &artreg_core::ukf::SigmaPoints<SVector<f64, 6>, 6>| {
        let h = DMatrix::from_fn(6, 13, |row, col| sp.points[col][row].exp());
        Ok(Some(Measurement {
            h,
            y: vec![target; 6],
            r: vec![rv; 6],
        }))
    };
    // MAP of x^2 / p + (y - e^x)^2 / r (convex here) by golden-section search on [0, 3].
    let cost = |x: f64| x * x / p + (target - x.exp()).powi(2) / rv;
    let (mut a, mut b) = (0.0_f64, 3.0_f64);
    let g = (5.0_f64.sqrt() - 1.0) / 2.0;
    for _ in 0..200 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if cost(c) < cost(d) {
            b = d
        } else {
            a = c
        }
    }
    let map = 0.5 * (a + b);
    let one = iterated_update(&x0, &p0, &w, 1, never, measure).unwrap();
    let five = iterated_update(&x0, &p0, &w, 5, never, measure).unwrap();
    let (e1, e5) = ((one.x[0] - map).abs(), (five.x[0] - map).abs());
    assert!(
        e5 < 0.5 * e1,
        "MAP {map}: one step {} (err {e1}), five {} (err {e5})",
        one.x[0],
        five.x[0]
    );
}

#[test]
fn weights_and_sigma_points_reproduce_mean_and_covariance() {
    for params in [
        UkfParams::default(),
        UkfParams {
            alpha: 0.5,
            beta: 2.0,
            kappa: 3.0,
        },
        UkfParams {
            alpha: 1.0,
            beta: 0.0,
            kappa: 1.0,
        },
    ] {
        let w = SigmaWeights::new(&params, 6).unwrap();
        assert!((w.wm.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(w.wc.iter().all(|&c| c >= 0.0));
        let mut rng = Rng(5);
        let x = SE3::exp(&rng.tangent(0.5, 1.0));
        let p = random_spd(&mut rng, 1e-3);
        let sp = sigma_points(&x, &p, &w).unwrap();
        let mut mean = Vector6::zeros();
        let mut cov = Matrix6::zeros();
        for (i, xi) in sp.xi.iter().enumerate() {
            mean += xi * w.wm[i];
            cov += xi * xi.transpose() * w.wc[i];
            assert!((x.lift(&sp.points[i]) - xi).amax() < 1e-12);
        }
        assert!(mean.amax() < 1e-15);
        assert!(rel_mat(&cov, &p) < 1e-12);
    }
}

#[test]
fn weights_that_would_be_negative_are_rejected() {
    // ukfm's alpha = 1e-3 gives Wc0 ~ -1e6.
    let e = SigmaWeights::new(
        &UkfParams {
            alpha: 1e-3,
            beta: 2.0,
            kappa: 0.0,
        },
        6,
    )
    .unwrap_err();
    assert!(e.to_string().contains("negative covariance weight"), "{e}");
    assert!(SigmaWeights::new(
        &UkfParams {
            alpha: 0.0,
            beta: 2.0,
            kappa: 0.0
        },
        6
    )
    .is_err());
    assert!(SigmaWeights::new(
        &UkfParams {
            alpha: 1.0,
            beta: 2.0,
            kappa: -6.0
        },
        6
    )
    .is_err());
    assert!(SigmaWeights::new(
        &UkfParams {
            alpha: f64::NAN,
            beta: 2.0,
            kappa: 0.0
        },
        6
    )
    .is_err());
}

/// The unscented prediction (paper eqs. 3-6) of the SE(3) random walk, with and without a known
/// world-frame increment `u` (`f(X) = u X Exp(w)`), is exactly `P + Q`: a left increment does not
/// move the right-tangent covariance (its adjoint acts on the other side).
#[test]
fn random_walk_prediction_is_p_plus_q() {
    let w = SigmaWeights::new(&UkfParams::default(), 6).unwrap();
    let mut rng = Rng(21);
    let x = SE3::exp(&rng.tangent(0.5, 1.0));
    let p = random_spd(&mut rng, 1e-3);
    let q = random_spd(&mut rng, 1e-5);
    let u = SE3::exp(&rng.tangent(0.1, 0.3));
    for inc in [None, Some(u)] {
        let (xp, pp) = unscented_predict(&x, &p, &q, &w, |s: &SE3, n: &Vector6<f64>| match &inc {
            Some(u) => u.compose(s).plus(n),
            None => s.plus(n),
        })
        .unwrap();
        let expect = inc.map_or(x, |u| u.compose(&x));
        assert!(expect.lift(&xp).amax() < 1e-12);
        assert!(rel_mat(&pp, &(p + q)) < 1e-10);
    }
    // A body-frame increment (X u) does move it, by Ad(u^-1): the test distinguishes the two.
    let (_, pb) = unscented_predict(&x, &p, &(Matrix6::identity() * 1e-30), &w, |s: &SE3, n| {
        s.compose(&u).plus(n)
    })
    .unwrap();
    let ad = u.inverse().adjoint();
    assert!(rel_mat(&pb, &(ad * p * ad.transpose())) < 1e-8);
    assert!(rel_mat(&pb, &p) > 1e-3);
}

/// Under very strong data (tiny R, many points) the posterior stays symmetric positive definite.
#[test]
fn posterior_stays_symmetric_positive_definite() {
    let w = SigmaWeights::new(&UkfParams::default(), 6).unwrap();
    let mut rng = Rng(8);
    let mut x = SE3::identity();
    let mut p = Matrix6::identity() * 1e-2;
    let model: Vec<_> = (0..500).map(|_| rng.tangent(0.1, 0.0)).collect();
    for _ in 0..30 {
        let out = iterated_update(
            &x,
            &p,
            &w,
            2,
            never,
            |sp: &artreg_core::ukf::SigmaPoints<SE3, 6>| {
                let n = 3 * model.len();
                let h = DMatrix::from_fn(n, 13, |row, col| {
                    let m = &model[row / 3];
                    sp.points[col].act(&nalgebra::Vector3::new(m[0], m[1], m[2]))[row % 3]
                });
                let y = (0..n).map(|row| model[row / 3][row % 3]).collect();
                Ok(Some(Measurement {
                    h,
                    y,
                    r: vec![1e-14; n],
                }))
            },
        )
        .unwrap();
        x = out.x;
        p = out.p;
        assert_eq!(p, p.transpose());
        assert!(p.cholesky().is_some(), "P+ lost positive definiteness: {p}");
    }
    // Noise-free data with sigma = 1e-7 m: the estimate stays at the truth to that level.
    assert!(x.log().amax() < 1e-7, "{}", x.log());
}

/// When rounding leaves `B = I + W^1/2 G W^1/2` indefinite (here a `G` with a negative
/// eigenvalue, which exact arithmetic never gives), the gain still returns a posterior that is
/// symmetric, positive semi-definite and no larger than the prior: `B`'s eigenvalues are
/// clamped to their exact lower bound 1.
#[test]
fn indefinite_innovation_system_keeps_the_posterior_within_the_prior() {
    use artreg_core::ukf::{gain_from_innovation, Innovation};
    let w = SigmaWeights::new(&UkfParams::default(), 6).unwrap();
    let mut rng = Rng(9);
    let p = random_spd(&mut rng, 1e-4);
    let sp = sigma_points(&SE3::identity(), &p, &w).unwrap();
    let a = DMatrix::from_fn(13, 13, |_, _| rng.normal());
    let gram = &a * a.transpose() * 1e8 - DMatrix::identity(13, 13) * 10.0;
    let terms = Innovation {
        gram,
        proj: DVector::from_fn(13, |_, _| rng.normal()),
        nu_r_nu: 1.0,
        dim: 13,
    };
    let gain = gain_from_innovation(&sp.xi, &w, &terms, None).unwrap();
    let post = gain.posterior;
    assert!(post.iter().all(|v| v.is_finite()));
    assert!((post - post.transpose()).amax() == 0.0);
    let floor = -1e-12 * p.amax();
    assert!(post.symmetric_eigen().eigenvalues.min() >= floor);
    let prior_minus_post = p - post;
    assert!(prior_minus_post.symmetric_eigen().eigenvalues.min() >= floor);
}
