"""The surface match (``TrackerConfig(measurement="surface")``): its settings' checks and, on
a box seen from a corner, the true pose as its fixed point (exact points, exact normals)."""

from __future__ import annotations

import numpy as np
import pytest

from artreg import Tracker, TrackerConfig

HALF = np.array([0.15, 0.10, 0.06])


def _box(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``n`` points uniform (area-weighted) on a box's surface and their outward normals."""
    areas = np.array([HALF[1] * HALF[2], HALF[0] * HALF[2], HALF[0] * HALF[1]])
    axis = rng.choice(3, size=n, p=areas / areas.sum())
    pts = rng.uniform(-HALF, HALF, size=(n, 3))
    sign = rng.choice([-1.0, 1.0], size=n)
    pts[np.arange(n), axis] = sign * HALF[axis]
    normals = np.zeros((n, 3))
    normals[np.arange(n), axis] = sign
    return pts, normals


@pytest.mark.parametrize(
    ("field", "value", "error"),
    [
        ("surface_neighbours", 0, ValueError),
        ("surface_neighbours", 65, ValueError),
        ("surface_neighbours", 2.0, TypeError),
        ("surface_patch", -0.5, ValueError),
        ("surface_patch", float("nan"), ValueError),
        ("surface_patch", "1", TypeError),
        ("surface_sigma_matches", 1, TypeError),
    ],
)
def test_bad_surface_settings_name_the_field(field, value, error) -> None:
    with pytest.raises(error, match=field):
        TrackerConfig(measurement="surface", **{field: value})


def test_surface_match_keeps_the_true_pose_where_point_to_plane_moves() -> None:
    """Exact scene points (fresh samples) on the faces a corner view sees, the filter at the
    true pose: every scene point lies on its own face's plane and among its 8 nearest model
    points one is usually on that face, so the surface rows nearly vanish; the nearest model
    point of a point near an edge is often on the other face, and point to plane moves."""
    rng = np.random.default_rng(5)
    model, normals = _box(rng, 1500)
    scene_local, scene_normals = _box(rng, 4000)
    towards = np.array([0.6, -0.5, 0.8])
    scene_local = scene_local[scene_normals @ towards > 0.05]
    theta = 0.5
    truth = np.eye(4)
    truth[:3, :3] = [
        [np.cos(theta), -np.sin(theta), 0],
        [np.sin(theta), np.cos(theta), 0],
        [0, 0, 1],
    ]
    truth[:3, 3] = [0.2, -0.1, 0.4]
    scene = scene_local @ truth[:3, :3].T + truth[:3, 3]

    def moved(measurement: str) -> float:
        cfg = TrackerConfig(
            measurement=measurement,
            surface_patch=float("inf"),
            search="kdtree",
            process_sigma_translation=1e-9,
            process_sigma_rotation=1e-9,
        )
        cov = np.diag([1e-8] * 3 + [1e-6] * 3)
        trk = Tracker(model, truth, config=cfg, covariance=cov, model_normals=normals)
        est = trk.update(scene).world_T_part
        return float(
            np.abs(model @ (est[:3, :3] - truth[:3, :3]).T + est[:3, 3] - truth[:3, 3]).max()
        )

    surface, plane = moved("surface"), moved("plane")
    assert plane > 5e-5, plane
    assert surface < 0.01 * plane, (surface, plane)
