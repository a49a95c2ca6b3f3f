"""Property tests of the Python API (issue 10), against independent references.

SE(3) against SciPy's ``Rotation`` and plain matrix algebra, the tracker against its own
contract (never raising on valid input, covariance symmetric positive definite), and the
nearest-neighbour index against a brute-force scan. Hypothesis runs derandomised (the same
examples every run) with a bounded number of examples, so the suite stays fast and
deterministic.
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from artreg import Tracker, TrackerConfig, se3
from artreg._core import ModelIndex

FAST = settings(
    derandomize=True,
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)

coord = st.floats(-5.0, 5.0, allow_nan=False)
# |w_k| <= 1.7 keeps |w| < 3 < pi, away from the logarithm's branch cut.
angle = st.floats(-1.7, 1.7, allow_nan=False)
tangent = st.tuples(coord, coord, coord, angle, angle, angle).map(np.array)


@FAST
@given(tangent)
def test_exp_matches_scipy_and_log_inverts_it(xi: np.ndarray) -> None:
    T = se3.exp(xi)
    np.testing.assert_allclose(T[:3, :3], Rotation.from_rotvec(xi[3:]).as_matrix(), atol=1e-12)
    np.testing.assert_array_equal(T[3], [0.0, 0.0, 0.0, 1.0])
    np.testing.assert_allclose(se3.log(T), xi, atol=1e-9)


@FAST
@given(tangent, tangent, tangent)
def test_group_laws_match_matrix_algebra(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> None:
    A, B, C = se3.exp(a), se3.exp(b), se3.exp(c)
    np.testing.assert_allclose(se3.compose(A, B), A @ B, atol=1e-12)
    np.testing.assert_allclose(
        se3.compose(se3.compose(A, B), C), se3.compose(A, se3.compose(B, C)), atol=1e-9
    )
    np.testing.assert_allclose(se3.inverse(A), np.linalg.inv(A), atol=1e-9)
    np.testing.assert_allclose(se3.compose(A, se3.inverse(A)), np.eye(4), atol=1e-12)
    np.testing.assert_allclose(se3.plus(A, se3.minus(B, A)), B, atol=1e-9)


@FAST
@given(tangent, arrays(np.float64, (7, 3), elements=coord))
def test_transform_points_is_r_p_plus_t(xi: np.ndarray, points: np.ndarray) -> None:
    T = se3.exp(xi)
    np.testing.assert_allclose(
        se3.transform_points(T, points), points @ T[:3, :3].T + T[:3, 3], atol=1e-12
    )


@FAST
@given(
    st.floats(-1.0, 1.0),
    st.floats(-1.0, 1.0),
    st.floats(-1.0, 1.0),
    st.floats(0.1, 1.0),
    st.floats(1e-3, 1e3),
)
def test_quaternions_round_trip_and_match_scipy(
    x: float, y: float, z: float, w: float, scale: float
) -> None:
    q = np.array([x, y, z, w]) * scale
    R = se3.from_quaternion(q)
    np.testing.assert_allclose(R, Rotation.from_quat(q).as_matrix(), atol=1e-12)
    back = se3.to_quaternion(R)
    np.testing.assert_allclose(back, q / np.linalg.norm(q) * np.sign(q[3]), atol=1e-12)


@settings(derandomize=True, max_examples=25, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    tangent.map(lambda x: x * [0.02, 0.02, 0.02, 0.3, 0.3, 0.3]),
    st.integers(4, 120),
    st.floats(0.0, 0.9),
    st.sampled_from(["grid", "kdtree"]),
)
def test_tracker_update_never_raises_and_keeps_the_covariance_spd(
    seed: int, motion: np.ndarray, n: int, outliers: float, search: str
) -> None:
    rng = np.random.default_rng(seed)
    model = rng.uniform(-0.04, 0.04, size=(n, 3))
    trk = Tracker(model, se3.exp(rng.normal(size=6) * 0.1), TrackerConfig(search=search))
    truth = trk.world_T_part
    for _ in range(4):
        truth = se3.exp(motion * 0.25) @ truth
        seen = model[rng.random(n) < 0.7]
        scene = se3.transform_points(truth, seen) + rng.normal(0, 0.001, seen.shape)
        junk = rng.uniform(-0.3, 0.3, size=(int(outliers * len(scene)) + 1, 3))
        est = trk.update(np.vstack([scene, junk]))
        P = est.covariance
        assert np.all(np.isfinite(P)) and np.all(np.isfinite(est.world_T_part))
        assert np.abs(P - P.T).max() <= 1e-12 * np.abs(P).max()
        assert np.linalg.eigvalsh(P).min() > 0.0
        assert 0.0 <= est.inlier_fraction <= 1.0


def _brute(points: np.ndarray, queries: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    d2 = ((queries[:, None, :] - points[None, :, :]) ** 2).sum(axis=2)
    idx = d2.argmin(axis=1)  # argmin returns the first (lowest) index on ties
    return idx, d2[np.arange(len(queries)), idx]


@FAST
@given(
    arrays(np.float64, st.tuples(st.integers(1, 60), st.just(3)), elements=st.floats(-0.1, 0.1)),
    arrays(np.float64, (25, 3), elements=st.floats(-0.15, 0.15)),
    st.integers(0, 8),
    st.sampled_from([("kdtree", 0.002), ("grid", 0.002), ("grid", 0.01)]),
)
def test_nearest_neighbour_equals_brute_force(
    points: np.ndarray, queries: np.ndarray, dups: int, kind: tuple[str, float]
) -> None:
    # Duplicated model points and queries on model points: exact ties, lowest index wins.
    points = np.vstack([points, points[: min(dups, len(points))]])
    queries = np.vstack([queries, points[:5]])
    idx, d2 = ModelIndex(points, kind=kind[0], cell=kind[1]).query(queries)
    want_idx, want_d2 = _brute(points, queries)
    np.testing.assert_array_equal(idx, want_idx)
    np.testing.assert_allclose(d2, want_d2, rtol=1e-12, atol=1e-300)
