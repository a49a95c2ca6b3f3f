"""The quadric tracker (with `point_first`) on a thin two-sided sheet: a model that samples
both faces of a 3 mm sheet (a knife's blade, a door panel) every 2 mm is tracked as well as
one that samples only the face in view. The truth is the simulated pose; the sheet's slide
along itself is not observable from one face, so the error is taken along what the face
fixes: its offset along the normal and its tilt. (A sheet much thinner than the model's
spacing is another matter: a scene point's nearest model point is then often on the far
face, whatever the fit.)"""

from __future__ import annotations

import numpy as np

from artreg import Tracker, TrackerConfig
from support import reference_ukf as ref

THICKNESS = 0.003
SPACING = 0.002
HALF = 0.05  # a 10 x 10 cm sheet
SIGMA = 0.0003  # the camera's noise, well below the thickness
SEEDS = range(6)
FRAMES = 8


def _face(rng: np.random.Generator, n: int, z: float) -> np.ndarray:
    return np.c_[rng.uniform(-HALF, HALF, (n, 2)), np.full(n, z)]


def _lattice(z: float, shift: float) -> np.ndarray:
    """A face sampled every SPACING (the far face's lattice shifted half a spacing)."""
    a = np.arange(-HALF, HALF + 1e-9, SPACING) + shift
    x, y = np.meshgrid(a, a)
    return np.c_[x.ravel(), y.ravel(), np.full(x.size, z)]


def _track(seed: int, two_sided: bool) -> tuple[float, float]:
    """Track the sheet through a turn of 2 degrees a frame about an in-plane axis; return the
    last frame's error of the seen face along its normal (m) and its tilt (rad)."""
    top = _lattice(THICKNESS / 2, 0.0)
    model = np.vstack([top, _lattice(-THICKNESS / 2, SPACING / 2)]) if two_sided else top
    turn = ref.exp(np.r_[0.0, 0.0, 0.0, np.radians(2.0), np.radians(1.0), 0.0])
    T = np.eye(4)
    T[:3, 3] = [0.0, 0.0, 0.6]
    # started within half the thickness of the seen face (from farther, the far face fits it
    # as well: without oriented normals the two faces look alike)
    T0 = T @ ref.exp(np.r_[0.0, 0.0, 0.0005, 0.01, -0.01, 0.0])
    # A turn of 2 degrees a frame moves the sheet's rim by about a spacing: the first
    # iteration's point rows (point_first) bring the iterate within the patches' reach.
    cfg = TrackerConfig(search="kdtree", sensor_sigma=SIGMA, point_first=True)
    trk = Tracker(model, T0, cfg)
    frame_rng = np.random.default_rng(1000 + seed)  # the same frames for both models
    for _ in range(FRAMES):
        T = T @ turn
        seen = _face(frame_rng, 600, THICKNESS / 2)
        cloud = ref.act(T, seen) + frame_rng.normal(0.0, SIGMA, (600, 3))
        est = trk.update(cloud)
    E = np.asarray(est.world_T_part)
    n_true, n_est = T[:3, 2], E[:3, 2]
    centre = ref.act(T, np.array([[0.0, 0.0, THICKNESS / 2]]))[0]
    offset = float(n_true @ (ref.act(E, np.array([[0.0, 0.0, THICKNESS / 2]]))[0] - centre))
    return abs(offset), float(np.arccos(np.clip(n_true @ n_est, -1.0, 1.0)))


def test_a_two_sided_sheet_is_tracked_as_well_as_its_seen_face() -> None:
    one = np.array([_track(s, two_sided=False) for s in SEEDS])
    two = np.array([_track(s, two_sided=True) for s in SEEDS])
    # One face: its offset within a fifth of the sensor sigma, its tilt within 3 mrad (the
    # turn, 35 mrad a frame with no increment given, leaves ~1 mrad of lag).
    assert one[:, 0].mean() < 1e-4 and one[:, 1].mean() < 3e-3, one
    # Both faces: within 0.1 mm and 1 mrad of that. Neighbourhoods spanning both faces fitted
    # the mid-plane, and the track sat half the thickness off the seen face (0.98 mm).
    assert two[:, 0].mean() < one[:, 0].mean() + 1e-4, (one, two)
    assert two[:, 1].mean() < one[:, 1].mean() + 1e-3, (one, two)
