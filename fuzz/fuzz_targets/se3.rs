//! SE(3) and SO(3) on arbitrary f64 (NaN, inf and 1e308 included): nothing may panic. On
//! moderate inputs (|w| < 3 rad, |v| < 10 m) the group laws must hold as well:
//! `log(exp(xi)) = xi`, `T T^-1 = I`, `J_l J_l^-1 = I`, `T Exp(d) T^-1 = Exp(Ad_T d)`,
//! `T^-1 (T p) = p`, and a checked matrix / quaternion round trip.
#![no_main]

use artreg_core::lie::LieGroup;
use artreg_core::{se3, so3, SE3, SO3};
use artreg_fuzz::{close, Bytes};
use libfuzzer_sys::fuzz_target;
use nalgebra::{Matrix3, Matrix4, Matrix6, Vector3, Vector6};

fn finite<I: IntoIterator<Item = f64>>(xs: I) -> bool {
    xs.into_iter().all(f64::is_finite)
}

/// Every function on whatever came in: only "no panic" is asked of it.
fn exercise(xi: &Vector6<f64>, d: &Vector6<f64>, p: &Vector3<f64>, m: &Matrix4<f64>, q: [f64; 4]) {
    let t = SE3::exp(xi);
    let _ = t.log();
    let u = t.inverse();
    let _ = t.compose(&u).log();
    let _ = t.plus(d).minus(&t);
    let _ = t.act(p);
    let _ = t.adjoint();
    let _ = se3::left_jacobian(xi);
    let _ = se3::right_jacobian(xi);
    let _ = se3::left_jacobian_inverse(xi);
    let _ = se3::right_jacobian_inverse(xi);
    let w = Vector3::new(xi[3], xi[4], xi[5]);
    let _ = so3::left_jacobian_inverse(&w);
    let _ = SO3::exp(&w).log();
    let _ = SO3::exp(&w).to_quaternion();
    // The checked constructors: errors are fine, and what they accept must survive every map.
    if let Ok(c) = SE3::from_matrix(m, "m") {
        let _ = c.log();
        let _ = c.inverse().compose(&c).log();
        let _ = c.adjoint();
        let _ = c.rotation().to_quaternion();
        let mut out = [[0.0; 3]; 1];
        c.act_many(&[[p.x, p.y, p.z]], &mut out);
    }
    if let Ok(r) = SO3::from_quaternion(q, "q") {
        let back = r.to_quaternion();
        if finite(q) {
            // A unit quaternion with w >= 0 whenever the input was finite and non-zero.
            let n: f64 = back.iter().map(|x| x * x).sum();
            assert!(close(n, 1.0, 1e-9), "to_quaternion not unit: {back:?}");
            assert!(back[3] >= 0.0);
        }
        let _ = r.log();
    }
    let _ = SO3::from_matrix(m.fixed_view::<3, 3>(0, 0).into(), "r");
}

fn assert_mat_close<const R: usize, const C: usize>(
    a: &nalgebra::SMatrix<f64, R, C>,
    b: &nalgebra::SMatrix<f64, R, C>,
    tol: f64,
    what: &str,
) {
    for (x, y) in a.iter().zip(b.iter()) {
        assert!(close(*x, *y, tol), "{what}: {a} vs {b}");
    }
}

/// The laws, on moderate inputs only.
fn laws(xi: &Vector6<f64>, d: &Vector6<f64>, p: &Vector3<f64>) {
    let t = SE3::exp(xi);
    let m = t.to_matrix();
    let r = t.rotation().matrix();
    assert_mat_close(&(r.transpose() * r), &Matrix3::identity(), 1e-12, "R^T R");
    assert!(r.determinant() > 0.0);
    let back = t.log();
    assert_mat_close(&back, xi, 1e-9, "log(exp(xi))");
    assert_mat_close(
        &t.compose(&t.inverse()).to_matrix(),
        &Matrix4::identity(),
        1e-9,
        "T T^-1",
    );
    let jl = se3::left_jacobian(xi) * se3::left_jacobian_inverse(xi);
    assert_mat_close(&jl, &Matrix6::identity(), 1e-8, "J_l J_l^-1");
    let jr = se3::right_jacobian(xi) * se3::right_jacobian_inverse(xi);
    assert_mat_close(&jr, &Matrix6::identity(), 1e-8, "J_r J_r^-1");
    let lhs = m * SE3::exp(d).to_matrix() * t.inverse().to_matrix();
    let rhs = SE3::exp(&(t.adjoint() * d)).to_matrix();
    assert_mat_close(&lhs, &rhs, 1e-8, "T Exp(d) T^-1 = Exp(Ad_T d)");
    assert_mat_close(&t.inverse().act(&t.act(p)), p, 1e-9, "T^-1 T p");
    // The checked constructor accepts what exp made, and plus/minus are inverse.
    let c = SE3::from_matrix(&m, "m").expect("exp gives a valid pose");
    assert_mat_close(&c.plus(d).minus(&c), d, 1e-8, "(T + d) - T");
    let q = t.rotation().to_quaternion();
    let r2 = SO3::from_quaternion(q, "q").expect("unit quaternion");
    assert_mat_close(r2.matrix(), r, 1e-12, "quaternion round trip");
    // Any finite, non-zero scale of a quaternion is the same rotation (squares overflow at
    // ~1e154: the norm must be taken scaled).
    for s in [1e-6, 1e150, 1e200, 1e300] {
        let big = SO3::from_quaternion(q.map(|c| c * s), "q").expect("scaled quaternion");
        assert_mat_close(big.matrix(), r, 1e-12, "scaled quaternion");
    }
}

fuzz_target!(|data: &[u8]| {
    let mut b = Bytes::new(data);
    let raw = b.u8() & 1 == 1;
    // Moderate: |v_k| < 5.7 (|v| < 10), |w_k| < 1.7 (|w| < 3 < pi, away from the log's cut).
    let v = b.array::<3>(raw, 5.7);
    let w = b.array::<3>(raw, 1.7);
    let xi = Vector6::new(v[0], v[1], v[2], w[0], w[1], w[2]);
    let dv = b.array::<3>(raw, 1.0);
    let dw = b.array::<3>(raw, 0.5);
    let d = Vector6::new(dv[0], dv[1], dv[2], dw[0], dw[1], dw[2]);
    let p = Vector3::from(b.array::<3>(raw, 10.0));
    let q = b.array::<4>(raw, 1.0);
    // A 4x4 either from raw bytes or near a valid pose (so the checks' accept path is reached).
    let m = if b.u8() & 1 == 1 {
        Matrix4::from_row_slice(&b.array::<16>(true, 1.0))
    } else {
        let mut m = SE3::exp(&xi).to_matrix();
        let k = usize::from(b.u8()) % 16;
        m[(k / 4, k % 4)] += b.raw() * 1e-7;
        m
    };
    exercise(&xi, &d, &p, &m, q);
    if !raw {
        laws(&xi, &d, &p);
    }
});
