"""The tracker's covariance against its errors (the default ``TrackerConfig``): NEES over seeded
sequences of the benchmark shapes and of views that leave directions unobserved, the variance
of an unobserved direction growing with the process noise, and the weak directions the
estimate reports.

NEES ``e^T P^-1 e`` (``e`` the error as a right tangent at the estimate) is taken at the last
frame of each sequence, so the samples are independent across seeds, and their mean is held
to the 95 % band of chi-square(d N) / N, its lower end divided by the inflation the tracker
applies on purpose: the Student's t weight of its rows (``ROBUST_DOF = 2``) keeps on average
``E[w] = 0.913`` of a Gaussian inlier's information, so its covariance is larger than the
estimate's spread by about ``1 / E[w]`` (computed below by quadrature). The camera's noise here
is 1 mm in every coordinate, the tracker's own noise model (a depth camera's noise along its
rays is less along most surface normals, and the covariance is then more conservative:
BENCHMARKS.md, "Covariance consistency"). The searches use the kd-tree: exact, as the grid is,
and cheaper to build for many short runs.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.stats import chi2, norm

from artreg import Tracker, TrackerConfig, se3
from support import degenerate as dg
from support import reference_ukf as ref
from support import scenes

CONFIG = TrackerConfig(search="kdtree")
SEEDS = range(40)
#: 1 / E[w]: the t weight min(1, (nu + 1) / (nu + x^2)) of a unit Gaussian residual x, nu = 2.
INFLATION = 1.0 / quad(lambda x: min(1.0, 3.0 / (2.0 + x * x)) * norm.pdf(x), -np.inf, np.inf)[0]


def _band(n: int, dof: int) -> tuple[float, float]:
    """The 95 % band of the mean of n independent chi-square(dof) samples, its lower end
    divided by the tracker's stated inflation."""
    return chi2.ppf(0.025, dof * n) / n / INFLATION, chi2.ppf(0.975, dof * n) / n


def _nees(truth: np.ndarray, est, keep: list[int]) -> float:
    e = se3.minus(truth, est.world_T_part)[keep]
    return float(e @ np.linalg.solve(est.covariance[np.ix_(keep, keep)], e))


def _benchmark_nees(shape: str, seed: int, keep: list[int], frames: int = 8) -> float:
    """One sequence of the accuracy benchmark's generator (one view, hidden points removed,
    10 % outliers within 10 cm, 2 mm and 0.015 rad of motion a frame), 500 points a frame,
    started 3 mm / 0.02 rad off: the last frame's NEES over the tangent indices `keep`."""
    sc = scenes.make_scene(seed, shape, frames=frames)
    rng = np.random.default_rng(1000 + seed)
    T0 = sc.poses[0] @ ref.exp(rng.normal(0, [0.003] * 3 + [0.02] * 3))
    trk = Tracker(sc.model, T0, CONFIG)
    for k in range(1, frames):
        est = trk.update(sc.view(k, n=500, outliers=0.1, isotropic=True))
    return _nees(sc.poses[-1], est, keep)


@pytest.mark.parametrize(
    ("shape", "keep"),
    [
        ("box", list(range(6))),
        ("l_shape", list(range(6))),
        # The cylinder's turn about its axis (the part's z) is a symmetry: its rims, where the
        # local quadrics fit two faces at once, still give it a spurious ~100-300 rad^-2 a
        # frame, so its error outgrows its variance as the benchmark turns it (BENCHMARKS.md).
        # The other five directions are held to their band.
        ("cylinder", [0, 1, 2, 3, 4]),
    ],
)
def test_nees_of_the_benchmark_shapes_lies_in_its_band(shape: str, keep: list[int]) -> None:
    values = [_benchmark_nees(shape, seed, keep) for seed in SEEDS]
    lo, hi = _band(len(values), len(keep))
    assert lo <= np.mean(values) <= hi, (shape, np.mean(values), (lo, hi))


def _run(seq: dg.Sequence, config: TrackerConfig = CONFIG, touch: bool = False):
    trk = Tracker(seq.model, seq.poses[0], config)
    ests = []
    for k in range(1, len(seq.poses)):
        contacts = seq.contacts[k] if touch else None
        ests.append(trk.update(seq.clouds[k], contacts))
    return ests


@pytest.mark.parametrize(
    "make",
    [dg.slab, dg.flat_cylinder, dg.sphere],
    ids=["slab", "flat_cylinder", "sphere"],
)
def test_nees_where_the_view_leaves_directions_unobserved(make) -> None:
    """The slab through its window (x, y and yaw unseen), the flat cylinder's round side (its
    turn and its slide along the axis unseen) and the half-seen sphere (every turn unseen),
    each random-walking along what is unseen with the tracker's own process noise: the NEES
    over all six directions is in its band, so the variance of what is unseen grew as the
    truth wandered."""
    values = []
    for seed in SEEDS:
        seq = make(seed, frames=8, walk=True)
        values.append(_nees(seq.poses[-1], _run(seq)[-1], list(range(6))))
    lo, hi = _band(len(values), 6)
    assert lo <= np.mean(values) <= hi, (np.mean(values), (lo, hi))


@pytest.mark.parametrize(
    "make",
    [dg.slab, dg.flat_cylinder, dg.sphere],
    ids=["slab", "flat_cylinder", "sphere"],
)
def test_the_unseen_variance_grows_with_the_process_noise(make) -> None:
    """Along the unseen direction u the reported variance stays near the prediction's,
    P0 + k Q (the frames add next to nothing there: at least 3/4 of it), for the default
    process noise and for twice its sigmas; and u lies in every frame's weak directions."""
    seq = make(3, frames=6)
    u = seq.unseen
    for factor in (1.0, 2.0):
        cfg = TrackerConfig(
            search="kdtree",
            process_sigma_translation=factor * CONFIG.process_sigma_translation,
            process_sigma_rotation=factor * CONFIG.process_sigma_rotation,
        )
        P0, Q = cfg.initial_covariance(), cfg.process_covariance()
        for k, est in enumerate(_run(seq, cfg), start=1):
            predicted = u @ (P0 + k * Q) @ u
            assert 0.75 * predicted <= u @ est.covariance @ u <= 1.001 * predicted, (k, factor)
            assert est.constrained(u) < 0.2, (k, factor)
            basis = est.weak_directions
            assert np.linalg.norm(basis.T @ (basis @ u)) > 0.9 * np.linalg.norm(u), (k, factor)


def test_the_slab_reports_what_its_window_and_its_contacts_see() -> None:
    """Through the window of its top face the slab's slides and its turn about the face's
    normal are the weak directions, the axes x, y and w_z; with contacts on its +x edge the
    slide along x is seen, and y is the one left."""
    seq = dg.slab(0, frames=5)
    axes = np.eye(6)
    seen = _run(seq)[-1]
    weak = np.abs(seen.weak_directions)
    np.testing.assert_allclose(weak[np.argsort(weak.argmax(axis=1))], axes[[0, 1, 5]], atol=1e-3)
    assert seen.constrained(axes[2]) > 0.99 and seen.constrained(axes[0]) < 0.01
    touched = _run(seq, touch=True)[-1]
    assert touched.constrained(axes[0]) > 0.9
    weak = touched.weak_directions
    assert weak.shape[0] == 1 and abs(weak[0, 1]) > 0.99, weak
