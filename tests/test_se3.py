"""artreg.se3 against independent references: scipy's Rotation and the matrix exponential.

The reference for SE(3) is ``scipy.linalg.expm`` / ``logm`` of the 4x4 twist matrix (the
definition of Exp/Log), and finite differences of it for the Jacobians: nothing shares code
with the Rust implementation.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm, logm
from scipy.spatial.transform import Rotation

from artreg import se3

RNG_SEED = 20261213


def twist_matrix(xi: np.ndarray) -> np.ndarray:
    v, w = xi[:3], xi[3:]
    m = np.zeros((4, 4))
    m[:3, :3] = [[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]
    m[:3, 3] = v
    return m


def ref_exp(xi: np.ndarray) -> np.ndarray:
    return expm(twist_matrix(xi))


def ref_log(T: np.ndarray) -> np.ndarray:
    m = np.real(logm(T))
    return np.array([m[0, 3], m[1, 3], m[2, 3], m[2, 1], m[0, 2], m[1, 0]])


def random_tangents(n: int, seed: int, max_angle: float = 3.0, scale: float = 1.0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = rng.uniform(0, max_angle, size=(n, 1))
    v = rng.uniform(-scale, scale, size=(n, 3))
    return np.hstack([v, axes * angles])


@pytest.fixture(params=["random", "near-identity"])
def tangents(request: pytest.FixtureRequest) -> np.ndarray:
    if request.param == "random":
        return random_tangents(64, RNG_SEED)
    return random_tangents(64, RNG_SEED + 1, max_angle=1e-8, scale=1e-8)


def test_exp_matches_matrix_exponential(tangents: np.ndarray) -> None:
    got = se3.exp(tangents)
    want = np.stack([ref_exp(x) for x in tangents])
    np.testing.assert_allclose(got, want, atol=1e-10)
    # One item gives the same as the batch.
    np.testing.assert_allclose(se3.exp(tangents[3]), want[3], atol=1e-10)


def test_rotation_part_matches_scipy(tangents: np.ndarray) -> None:
    T = se3.exp(tangents)
    np.testing.assert_allclose(
        T[:, :3, :3], Rotation.from_rotvec(tangents[:, 3:]).as_matrix(), atol=1e-10
    )
    q = se3.to_quaternion(T[:, :3, :3])
    q_ref = Rotation.from_matrix(T[:, :3, :3]).as_quat()
    q_ref *= np.sign(q_ref[:, 3:4] + (q_ref[:, 3:4] == 0))  # same hemisphere: w >= 0
    np.testing.assert_allclose(q, q_ref, atol=1e-10)
    np.testing.assert_allclose(se3.from_quaternion(q_ref), T[:, :3, :3], atol=1e-10)


def test_log_matches_matrix_logarithm() -> None:
    xis = random_tangents(64, RNG_SEED + 2, max_angle=3.0)
    T = np.stack([ref_exp(x) for x in xis])
    got = se3.log(T)
    np.testing.assert_allclose(got, np.stack([ref_log(t) for t in T]), atol=1e-9)
    np.testing.assert_allclose(got, xis, atol=1e-9)


def test_log_near_pi_returns_the_same_rotation() -> None:
    rng = np.random.default_rng(RNG_SEED + 3)
    axes = rng.normal(size=(32, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    R = Rotation.from_rotvec(axes * (np.pi - 1e-10)).as_matrix()
    T = np.tile(np.eye(4), (32, 1, 1))
    T[:, :3, :3] = R
    w = se3.log(T)[:, 3:]
    np.testing.assert_allclose(np.linalg.norm(w, axis=1), np.pi - 1e-10, atol=1e-8)
    np.testing.assert_allclose(Rotation.from_rotvec(w).as_matrix(), R, atol=1e-10)


def test_compose_inverse_plus_minus() -> None:
    a = se3.exp(random_tangents(32, RNG_SEED + 4))
    b = se3.exp(random_tangents(32, RNG_SEED + 5))
    np.testing.assert_allclose(se3.compose(a, b), a @ b, atol=1e-12)
    np.testing.assert_allclose(se3.compose(a[0], b), a[0] @ b, atol=1e-12)  # broadcast
    np.testing.assert_allclose(se3.inverse(a), np.linalg.inv(a), atol=1e-10)
    d = random_tangents(32, RNG_SEED + 6, max_angle=2.0)
    np.testing.assert_allclose(se3.plus(a, d), a @ np.stack([ref_exp(x) for x in d]), atol=1e-10)
    np.testing.assert_allclose(se3.minus(se3.plus(a, d), a), d, atol=1e-9)
    rel = np.linalg.inv(b) @ a
    np.testing.assert_allclose(se3.minus(a, b), np.stack([ref_log(t) for t in rel]), atol=1e-9)


def test_adjoint_conjugates_twists() -> None:
    T = se3.exp(random_tangents(16, RNG_SEED + 7))
    xi = random_tangents(16, RNG_SEED + 8)
    ad = se3.adjoint(T)
    lhs = np.stack([twist_matrix(a @ x) for a, x in zip(ad, xi, strict=True)])
    rhs = np.stack([t @ twist_matrix(x) @ np.linalg.inv(t) for t, x in zip(T, xi, strict=True)])
    np.testing.assert_allclose(lhs, rhs, atol=1e-10)


def numeric_right_jacobian(xi: np.ndarray, h: float = 1e-6) -> np.ndarray:
    base_inv = np.linalg.inv(ref_exp(xi))
    cols = []
    for k in range(6):
        d = np.zeros(6)
        d[k] = h
        fwd = ref_log(base_inv @ ref_exp(xi + d))
        bwd = ref_log(base_inv @ ref_exp(xi - d))
        cols.append((fwd - bwd) / (2 * h))
    return np.stack(cols, axis=1)


def test_jacobians_match_finite_differences_of_expm() -> None:
    xis = random_tangents(12, RNG_SEED + 9, max_angle=2.5)
    jr = se3.right_jacobian(xis)
    jl = se3.left_jacobian(xis)
    for x, r, l in zip(xis, jr, jl, strict=True):
        np.testing.assert_allclose(r, numeric_right_jacobian(x), atol=1e-6)
        np.testing.assert_allclose(l, numeric_right_jacobian(-x), atol=1e-6)  # J_l(x) = J_r(-x)
    np.testing.assert_allclose(
        se3.right_jacobian_inverse(xis) @ jr, np.tile(np.eye(6), (12, 1, 1)), atol=1e-10
    )
    np.testing.assert_allclose(
        se3.left_jacobian_inverse(xis) @ jl, np.tile(np.eye(6), (12, 1, 1)), atol=1e-10
    )


def test_transform_points_broadcasts() -> None:
    T = se3.exp(random_tangents(20, RNG_SEED + 10))
    p = np.random.default_rng(RNG_SEED + 11).normal(size=(20, 3))
    want = np.einsum("nij,nj->ni", T[:, :3, :3], p) + T[:, :3, 3]
    np.testing.assert_allclose(se3.transform_points(T, p), want, atol=1e-12)
    np.testing.assert_allclose(
        se3.transform_points(T[0], p), p @ T[0, :3, :3].T + T[0, :3, 3], atol=1e-12
    )
    np.testing.assert_allclose(
        se3.transform_points(T, p[0]), T[:, :3, :3] @ p[0] + T[:, :3, 3], atol=1e-12
    )
    np.testing.assert_allclose(
        se3.transform_points(T[0], p[0]),
        want[0] if False else T[0, :3, :3] @ p[0] + T[0, :3, 3],
        atol=1e-12,
    )


def test_strided_and_readonly_inputs_are_read_and_never_modified() -> None:
    big = random_tangents(40, RNG_SEED + 12)
    strided = big[::2]  # non-contiguous view
    readonly = big.copy()
    readonly.flags.writeable = False
    before = big.copy()
    np.testing.assert_allclose(se3.exp(strided), se3.exp(np.ascontiguousarray(strided)), atol=0)
    np.testing.assert_allclose(se3.exp(readonly), se3.exp(before), atol=0)
    fortran = np.asfortranarray(se3.exp(big))
    np.testing.assert_allclose(se3.log(fortran), se3.log(np.ascontiguousarray(fortran)), atol=0)
    np.testing.assert_array_equal(big, before)


def test_lists_are_read_as_float64() -> None:
    np.testing.assert_allclose(se3.exp([0, 0, 0, 0, 0, 0]), np.eye(4))


# --- bad input: every public function -------------------------------------------------------

TANGENT_FUNCS = [
    se3.exp,
    se3.left_jacobian,
    se3.right_jacobian,
    se3.left_jacobian_inverse,
    se3.right_jacobian_inverse,
]
POSE_FUNCS = [se3.log, se3.inverse, se3.adjoint]


@pytest.mark.parametrize("f", TANGENT_FUNCS)
def test_tangent_functions_reject_bad_input(f) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValueError, match=r"xi must have shape \(6,\) or \(N, 6\), got \(5,\)"):
        f(np.zeros(5))
    with pytest.raises(ValueError, match=r"got \(2, 3, 6\)"):
        f(np.zeros((2, 3, 6)))
    with pytest.raises(TypeError, match=r"xi must be an array of real numbers, got .* bool"):
        f(np.zeros(6, dtype=bool))
    with pytest.raises(TypeError, match="complex"):
        f(np.zeros(6, dtype=complex))
    bad = np.zeros((3, 6))
    bad[2, 4] = np.nan
    with pytest.raises(ValueError, match=r"xi must be finite .*item 2"):
        f(bad)
    with pytest.raises(ValueError, match="xi must be finite"):
        f(np.array([0, 0, np.inf, 0, 0, 0]))
    with pytest.raises(TypeError, match="xi must be"):
        f("not numbers")


@pytest.mark.parametrize("f", POSE_FUNCS)
def test_pose_functions_reject_bad_input(f) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValueError, match=r"T must have shape \(4, 4\) or \(N, 4, 4\)"):
        f(np.eye(3))
    with pytest.raises(TypeError, match="T must be an array of real numbers"):
        f(np.eye(4, dtype=np.complex64))
    scaled = np.eye(4)
    scaled[:3, :3] *= 1.01
    with pytest.raises(ValueError, match="T is not a rotation"):
        f(scaled)
    reflection = np.diag([1.0, 1.0, -1.0, 1.0])
    with pytest.raises(ValueError, match="T is not a rotation"):
        f(reflection)
    projective = np.eye(4)
    projective[3, 0] = 0.1
    with pytest.raises(ValueError, match=r"T must have bottom row \[0, 0, 0, 1\]"):
        f(projective)
    batch = np.tile(np.eye(4), (4, 1, 1))
    batch[1, 0, 3] = np.nan
    with pytest.raises(ValueError, match=r"T must be finite .*item 1"):
        f(batch)
    # Within the stated tolerance (1e-6) a rotation is accepted as given.
    nearly = np.eye(4)
    nearly[0, 1] = 5e-7
    f(nearly)


def test_binary_functions_reject_bad_input() -> None:
    eye = np.eye(4)
    with pytest.raises(ValueError, match="T1 has 3 items and T2 has 2"):
        se3.compose(np.tile(eye, (3, 1, 1)), np.tile(eye, (2, 1, 1)))
    with pytest.raises(ValueError, match="T2 must have shape"):
        se3.minus(eye, np.eye(3))
    with pytest.raises(ValueError, match="xi must be finite"):
        se3.plus(eye, np.full(6, np.nan))
    with pytest.raises(
        ValueError, match=r"points must have shape \(3,\) or \(N, 3\), got \(4, 2\)"
    ):
        se3.transform_points(eye, np.zeros((4, 2)))
    with pytest.raises(ValueError, match="T has 2 items and points has 5"):
        se3.transform_points(np.tile(eye, (2, 1, 1)), np.zeros((5, 3)))
    with pytest.raises(TypeError, match="points must be an array of real numbers"):
        se3.transform_points(eye, np.zeros((5, 3), dtype=object))


def test_quaternion_functions_reject_bad_input() -> None:
    with pytest.raises(ValueError, match="q must have non-zero norm"):
        se3.from_quaternion(np.zeros(4))
    with pytest.raises(ValueError, match=r"q must have shape \(4,\)"):
        se3.from_quaternion(np.zeros(3))
    with pytest.raises(ValueError, match="R is not a rotation"):
        se3.to_quaternion(np.ones((3, 3)))
    with pytest.raises(TypeError, match="R must be an array of real numbers"):
        se3.to_quaternion(np.eye(3, dtype=bool))


def test_empty_batches_give_empty_results() -> None:
    assert se3.exp(np.zeros((0, 6))).shape == (0, 4, 4)
    assert se3.transform_points(np.eye(4), np.zeros((0, 3))).shape == (0, 3)
