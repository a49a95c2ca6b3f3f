//! One generic property harness (manif's `common_tester.h` style) run over three fixtures:
//! identity, near-identity (1e-8 scale, exercising the Taylor branches) and random.
//! Every Jacobian is checked against finite differences of the group operations.

use artreg_core::lie::LieGroup;
use artreg_core::{se3, so3, SE3, SO3};
use nalgebra::{Matrix3, Matrix4, Matrix6, Vector3, Vector6};

#[path = "common/rng.rs"]
mod rng;
use rng::Rng;

impl Rng {
    /// A tangent vector with translation in [-s, s]^3 and rotation angle below `max_angle`.
    fn tangent(&mut self, s: f64, max_angle: f64) -> Vector6<f64> {
        let v = Vector3::new(
            self.uniform(-s, s),
            self.uniform(-s, s),
            self.uniform(-s, s),
        );
        let axis = Vector3::new(
            self.uniform(-1.0, 1.0),
            self.uniform(-1.0, 1.0),
            self.uniform(-1.0, 1.0),
        )
        .normalize();
        let w = axis * self.uniform(0.0, max_angle);
        Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z)
    }
}

#[derive(Clone, Copy, Debug)]
enum Fixture {
    Identity,
    NearIdentity,
    Random,
}

const FIXTURES: [Fixture; 3] = [Fixture::Identity, Fixture::NearIdentity, Fixture::Random];
const SAMPLES: usize = 200;

/// Tangent vectors of the fixture, |theta| < pi so that Log(Exp xi) = xi holds.
fn tangents(fixture: Fixture, seed: u64) -> Vec<Vector6<f64>> {
    let mut rng = Rng(seed);
    (0..SAMPLES)
        .map(|_| match fixture {
            Fixture::Identity => Vector6::zeros(),
            Fixture::NearIdentity => rng.tangent(1e-8, 1e-8),
            Fixture::Random => rng.tangent(2.0, std::f64::consts::PI - 1e-3),
        })
        .collect()
}

fn elements(fixture: Fixture, seed: u64) -> Vec<SE3> {
    tangents(fixture, seed).iter().map(SE3::exp).collect()
}

fn assert_close(a: &[f64], b: &[f64], tol: f64, what: &str) {
    let err = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(
        err <= tol,
        "{what}: max abs error {err:.3e} > {tol:.0e}\n a={a:?}\n b={b:?}"
    );
}

fn mat(t: &SE3) -> Vec<f64> {
    t.to_matrix().as_slice().to_vec()
}

#[test]
fn exp_log_round_trips() {
    for f in FIXTURES {
        for (xi, x) in tangents(f, 1).iter().zip(elements(f, 2)) {
            assert_close(
                SE3::exp(xi).log().as_slice(),
                xi.as_slice(),
                1e-9,
                &format!("{f:?} Log(Exp xi)"),
            );
            assert_close(
                &mat(&SE3::exp(&x.log())),
                &mat(&x),
                1e-12,
                &format!("{f:?} Exp(Log X)"),
            );
        }
    }
}

#[test]
fn compose_inverse_and_associativity() {
    for f in FIXTURES {
        let xs = elements(f, 3);
        let ys = elements(f, 4);
        let zs = elements(f, 5);
        for ((x, y), z) in xs.iter().zip(&ys).zip(&zs) {
            let id = mat(&SE3::identity());
            assert_close(&mat(&x.compose(&x.inverse())), &id, 1e-12, "X X^-1");
            assert_close(&mat(&x.inverse().compose(x)), &id, 1e-12, "X^-1 X");
            assert_close(
                &mat(&x.compose(y).compose(z)),
                &mat(&x.compose(&y.compose(z))),
                1e-12,
                "assoc",
            );
            assert_close(
                &mat(&x.compose(y).inverse()),
                &mat(&y.inverse().compose(&x.inverse())),
                1e-12,
                "(XY)^-1",
            );
            let m = x.to_matrix() * y.to_matrix();
            assert_close(
                &mat(&x.compose(y)),
                m.as_slice(),
                1e-12,
                "compose = matrix product",
            );
        }
    }
}

#[test]
fn plus_minus_round_trips() {
    for f in FIXTURES {
        let xs = elements(f, 6);
        let small = tangents(f, 7);
        for (x, d) in xs.iter().zip(&small) {
            assert_close(
                x.plus(d).minus(x).as_slice(),
                d.as_slice(),
                1e-9,
                "(X + d) - X",
            );
            let y = x.plus(d);
            assert_close(&mat(&x.plus(&y.minus(x))), &mat(&y), 1e-12, "X + (Y - X)");
        }
    }
}

fn hat6(xi: &Vector6<f64>) -> Matrix4<f64> {
    let mut m = Matrix4::zeros();
    m.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&so3::hat(&Vector3::new(xi[3], xi[4], xi[5])));
    m.fixed_view_mut::<3, 1>(0, 3)
        .copy_from(&Vector3::new(xi[0], xi[1], xi[2]));
    m
}

#[test]
fn adjoint_conjugates_the_algebra() {
    for f in FIXTURES {
        for (x, xi) in elements(f, 8).iter().zip(tangents(Fixture::Random, 9)) {
            let lhs = hat6(&(x.adjoint() * xi));
            let rhs = x.to_matrix() * hat6(&xi) * x.inverse().to_matrix();
            assert_close(
                lhs.as_slice(),
                rhs.as_slice(),
                1e-12,
                "Ad(X) xi^ = X xi^ X^-1",
            );
            // T Exp(xi) = Exp(Ad_T xi) T, and Ad is a homomorphism.
            let a = x.compose(&SE3::exp(&xi));
            let b = SE3::exp(&(x.adjoint() * xi)).compose(x);
            assert_close(&mat(&a), &mat(&b), 1e-11, "T Exp(xi) = Exp(Ad xi) T");
            assert_close(
                (x.inverse().adjoint() * x.adjoint()).as_slice(),
                Matrix6::<f64>::identity().as_slice(),
                1e-12,
                "Ad(X^-1) Ad(X) = I",
            );
        }
    }
}

#[test]
fn hat_vee_are_inverse() {
    let mut rng = Rng(10);
    for _ in 0..SAMPLES {
        let w = Vector3::new(
            rng.uniform(-3.0, 3.0),
            rng.uniform(-3.0, 3.0),
            rng.uniform(-3.0, 3.0),
        );
        assert_close(
            so3::vee(&so3::hat(&w)).as_slice(),
            w.as_slice(),
            0.0,
            "vee(hat w)",
        );
        let p = Vector3::new(
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
        );
        assert_close(
            (so3::hat(&w) * p).as_slice(),
            w.cross(&p).as_slice(),
            1e-15,
            "hat(w) p = w x p",
        );
    }
}

/// Central finite difference of a tangent-valued function of a tangent perturbation.
fn numeric_jacobian(f: impl Fn(&Vector6<f64>) -> Vector6<f64>) -> Matrix6<f64> {
    let h = 1e-6;
    let mut j = Matrix6::zeros();
    for k in 0..6 {
        let mut d = Vector6::zeros();
        d[k] = h;
        let col = (f(&d) - f(&-d)) / (2.0 * h);
        j.set_column(k, &col);
    }
    j
}

#[test]
fn jacobians_match_finite_differences() {
    for f in FIXTURES {
        // Keep |theta| away from pi: Log wraps there and finite differences straddle the cut.
        let xis: Vec<_> = tangents(f, 11).into_iter().map(|x| x * 0.8).collect();
        for xi in &xis {
            let exp_xi = SE3::exp(xi);
            // Exp(xi + d) = Exp(xi) Exp(J_r d)  =>  J_r = d/dd [ (Exp(xi + d)) (-) Exp(xi) ]
            let jr = numeric_jacobian(|d| SE3::exp(&(xi + d)).minus(&exp_xi));
            assert_close(
                se3::right_jacobian(xi).as_slice(),
                jr.as_slice(),
                1e-7,
                &format!("{f:?} J_r"),
            );
            // Exp(xi + d) = Exp(J_l d) Exp(xi)
            let jl = numeric_jacobian(|d| SE3::exp(&(xi + d)).compose(&exp_xi.inverse()).log());
            assert_close(
                se3::left_jacobian(xi).as_slice(),
                jl.as_slice(),
                1e-7,
                &format!("{f:?} J_l"),
            );
            let i6 = Matrix6::<f64>::identity();
            let prod_l = se3::left_jacobian(xi) * se3::left_jacobian_inverse(xi);
            let prod_r = se3::right_jacobian(xi) * se3::right_jacobian_inverse(xi);
            assert_close(prod_l.as_slice(), i6.as_slice(), 1e-10, "J_l J_l^-1");
            assert_close(prod_r.as_slice(), i6.as_slice(), 1e-10, "J_r J_r^-1");
            // The adjoint is the Jacobian of X Exp(d) X^-1 at d = 0.
            let ad = numeric_jacobian(|d| {
                exp_xi
                    .compose(&SE3::exp(d))
                    .compose(&exp_xi.inverse())
                    .log()
            });
            assert_close(
                exp_xi.adjoint().as_slice(),
                ad.as_slice(),
                1e-7,
                "Ad as Jacobian",
            );
        }
    }
}

#[test]
fn so3_jacobians_match_finite_differences() {
    let mut rng = Rng(12);
    for scale in [0.0, 1e-8, 0.05, 0.099, 0.101, 1.0, 2.5] {
        for _ in 0..50 {
            let axis = Vector3::new(
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 1.0),
            )
            .normalize();
            let w = axis * scale;
            let h = 1e-6;
            let mut jr = Matrix3::zeros();
            for k in 0..3 {
                let mut d = Vector3::zeros();
                d[k] = h;
                let fwd = SO3::exp(&(w + d)).minus(&SO3::exp(&w));
                let bwd = SO3::exp(&(w - d)).minus(&SO3::exp(&w));
                jr.set_column(k, &((fwd - bwd) / (2.0 * h)));
            }
            assert_close(
                so3::right_jacobian(&w).as_slice(),
                jr.as_slice(),
                1e-8,
                "SO3 J_r",
            );
            let prod = so3::left_jacobian(&w) * so3::left_jacobian_inverse(&w);
            assert_close(
                prod.as_slice(),
                Matrix3::<f64>::identity().as_slice(),
                1e-12,
                "SO3 J_l J_l^-1",
            );
        }
    }
}

/// The Taylor and closed-form branches agree where they meet.
#[test]
fn small_angle_branches_are_continuous() {
    let axis = Vector3::new(0.3, -0.5, 0.8).normalize();
    let v = Vector3::new(0.2, -0.1, 0.4);
    let below = so3::SMALL_ANGLE * (1.0 - 1e-9);
    let above = so3::SMALL_ANGLE * (1.0 + 1e-9);
    let xi = |t: f64| {
        let w = axis * t;
        Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z)
    };
    let (a, b) = (xi(below), xi(above));
    assert_close(
        se3::left_jacobian(&a).as_slice(),
        se3::left_jacobian(&b).as_slice(),
        1e-9,
        "J_l at cut",
    );
    assert_close(
        se3::left_jacobian_inverse(&a).as_slice(),
        se3::left_jacobian_inverse(&b).as_slice(),
        1e-9,
        "J_l^-1 at cut",
    );
    assert_close(&mat(&SE3::exp(&a)), &mat(&SE3::exp(&b)), 1e-9, "Exp at cut");
}

#[test]
fn log_near_pi() {
    let mut rng = Rng(13);
    for eps in [0.0, 1e-12, 1e-9, 1e-6, 1e-3] {
        for _ in 0..50 {
            let axis = Vector3::new(
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 1.0),
            )
            .normalize();
            let w = axis * (std::f64::consts::PI - eps);
            let r = SO3::exp(&w);
            let back = r.log();
            // At exactly pi, w and -w are the same rotation: compare the rotations, and the angle.
            assert!(
                (back.norm() - (std::f64::consts::PI - eps)).abs() < 1e-9,
                "angle at pi - {eps}"
            );
            assert_close(
                SO3::exp(&back).matrix().as_slice(),
                r.matrix().as_slice(),
                1e-12,
                "Exp(Log R) near pi",
            );
            if eps >= 1e-6 {
                assert_close(back.as_slice(), w.as_slice(), 1e-8, "Log near pi");
            }
        }
    }
}

#[test]
fn quaternion_round_trips() {
    for f in FIXTURES {
        for x in elements(f, 14) {
            let q = x.rotation().to_quaternion();
            assert!(q[3] >= 0.0);
            let back = SO3::from_quaternion(q, "q").unwrap();
            assert_close(
                back.matrix().as_slice(),
                x.rotation().matrix().as_slice(),
                1e-12,
                "quat round trip",
            );
        }
    }
    // Half turns about each axis hit every branch of Shepperd's method.
    for axis in [Vector3::x(), Vector3::y(), Vector3::z()] {
        let r = SO3::exp(&(axis * std::f64::consts::PI));
        let q = r.to_quaternion();
        let back = SO3::from_quaternion(q, "q").unwrap();
        assert_close(
            back.matrix().as_slice(),
            r.matrix().as_slice(),
            1e-12,
            "half turn",
        );
    }
}

#[test]
fn act_many_matches_act() {
    let x = elements(Fixture::Random, 15)[0];
    let mut rng = Rng(16);
    let pts: Vec<[f64; 3]> = (0..100)
        .map(|_| {
            [
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 1.0),
            ]
        })
        .collect();
    let mut out = vec![[0.0; 3]; pts.len()];
    x.act_many(&pts, &mut out);
    for (p, o) in pts.iter().zip(&out) {
        let q = x.act(&Vector3::new(p[0], p[1], p[2]));
        assert_close(o, q.as_slice(), 1e-15, "act_many");
    }
}

#[test]
fn invalid_inputs_are_errors() {
    let mut m = Matrix4::identity();
    m[(0, 0)] = 2.0;
    assert!(matches!(
        SE3::from_matrix(&m, "T"),
        Err(artreg_core::Error::NotRotation { arg: "T", .. })
    ));
    let mut m = Matrix4::identity();
    m[(3, 0)] = 0.5;
    assert!(matches!(
        SE3::from_matrix(&m, "T"),
        Err(artreg_core::Error::NotHomogeneous { .. })
    ));
    let mut m = Matrix4::identity();
    m[(1, 2)] = f64::NAN;
    assert!(matches!(
        SE3::from_matrix(&m, "T"),
        Err(artreg_core::Error::NonFinite { .. })
    ));
    let reflection = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
    assert!(SO3::from_matrix(reflection, "R").is_err());
    assert!(SO3::from_quaternion([0.0; 4], "q").is_err());
    // Within tolerance is accepted.
    let mut m = Matrix4::identity();
    m[(0, 1)] = 1e-7;
    assert!(SE3::from_matrix(&m, "T").is_ok());
}
